// A vector with its storage inline: at most N elements, never a heap allocation. The solver's
// boxes (3f <= 12 intervals, or 6 pose coordinates) and square-subsystem row lists use it, so that
// copying, returning and storing them costs no malloc on the real-time path (issue 13, point 3).
// The interface is the part of std::vector the solver uses; growing past N throws length_error.
#pragma once

#include <algorithm>
#include <cstddef>
#include <initializer_list>
#include <stdexcept>

namespace cdprkit {

template <class T, int N>
class SmallVector {
  public:
    using value_type = T;
    using size_type = std::size_t;
    using iterator = T*;
    using const_iterator = const T*;
    static constexpr size_type capacity_limit = N;

    SmallVector() = default;
    explicit SmallVector(size_type n) { resize(n); }
    SmallVector(size_type n, const T& value) { assign(n, value); }
    template <class It, class = decltype(*std::declval<It>())>
    SmallVector(It first, It last) {
        assign(first, last);
    }
    SmallVector(std::initializer_list<T> values) { assign(values.begin(), values.end()); }

    size_type size() const { return size_; }
    bool empty() const { return size_ == 0; }
    static constexpr size_type capacity() { return N; }
    T* data() { return items_; }
    const T* data() const { return items_; }
    T& operator[](size_type i) { return items_[i]; }
    const T& operator[](size_type i) const { return items_[i]; }
    T* begin() { return items_; }
    T* end() { return items_ + size_; }
    const T* begin() const { return items_; }
    const T* end() const { return items_ + size_; }
    T& front() { return items_[0]; }
    T& back() { return items_[size_ - 1]; }
    const T& front() const { return items_[0]; }
    const T& back() const { return items_[size_ - 1]; }

    void clear() { size_ = 0; }
    void resize(size_type n) { resize(n, T()); }
    void resize(size_type n, const T& value) {
        check(n);
        for (size_type i = size_; i < n; ++i) items_[i] = value;
        size_ = n;
    }
    void assign(size_type n, const T& value) {
        check(n);
        std::fill(items_, items_ + n, value);
        size_ = n;
    }
    template <class It>
    void assign(It first, It last) {
        size_type n = 0;
        for (It it = first; it != last; ++it) {
            check(n + 1);
            items_[n++] = *it;
        }
        size_ = n;
    }
    void push_back(const T& value) {
        check(size_ + 1);
        items_[size_++] = value;
    }
    void pop_back() { --size_; }

    friend bool operator==(const SmallVector& a, const SmallVector& b) {
        return a.size_ == b.size_ && std::equal(a.begin(), a.end(), b.begin());
    }
    friend bool operator!=(const SmallVector& a, const SmallVector& b) { return !(a == b); }

  private:
    static void check(size_type n) {
        if (n > size_type(N)) throw std::length_error("SmallVector: more than its inline capacity");
    }
    T items_[N] = {};
    size_type size_ = 0;
};

}  // namespace cdprkit
