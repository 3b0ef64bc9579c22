// A controller-style loop on a cdprkit bundle: load once, then one certified pose per sample.
//
//   cdprkit_example BUNDLE LENGTHS.csv [--track MAX_SPEED MAX_ANGULAR_SPEED] [--tolerance METRES]
//
// LENGTHS.csv: one sample a line, "t,l_1,...,l_m" (seconds, metres); lines starting with '#' are
// skipped. --tolerance: the lengths are noisy by up to that much (the enclose path). Prints one
// line a sample: index, status, position (3), rotation (9, row-major), the position enclosure
// (min 3, max 3), "tracked" (decided in the tracker's box) or "-", the boxes, the solve time the
// library measured and the whole call's time in microseconds, the worst cable (-1: none),
// injective (0/1) and the largest residual (metres); then a '#' line with the number of heap
// allocations made inside the solve calls after the first (a replaced global operator new counts
// them; with exact lengths there are none: docs/user-guide.md).
#include <cdprkit/cdprkit.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <new>
#include <sstream>
#include <string>
#include <vector>

namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
}  // namespace

void* operator new(std::size_t size) {
    if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(size ? size : 1)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

int main(int argc, char** argv) {
    bool track = false, usage = argc < 3;
    double max_speed = 0.0, max_angular_speed = 0.0;
    cdprkit::Options options;
    for (int a = 3; a < argc && !usage; ++a) {
        if (std::strcmp(argv[a], "--track") == 0 && a + 2 < argc) {
            track = true;
            max_speed = std::atof(argv[++a]);
            max_angular_speed = std::atof(argv[++a]);
        } else if (std::strcmp(argv[a], "--tolerance") == 0 && a + 1 < argc) {
            options.tolerance = std::atof(argv[++a]);
        } else {
            usage = true;
        }
    }
    if (usage) {
        std::fprintf(stderr, "usage: %s BUNDLE LENGTHS.csv [--track MAX_SPEED MAX_ANGULAR_SPEED] [--tolerance M]\n",
                     argv[0]);
        return 2;
    }
    try {
        const cdprkit::Bundle bundle = cdprkit::Bundle::load(argv[1], options);
        const int m = bundle.num_cables();

        // The whole trajectory first, so that the loop below does nothing but solve.
        std::ifstream in(argv[2]);
        if (!in) throw cdprkit::Error(std::string(argv[2]) + ": cannot be read");
        std::vector<double> times, lengths;
        std::string line;
        for (int row = 1; std::getline(in, line); ++row) {
            if (line.empty() || line[0] == '#') continue;
            std::stringstream fields(line);
            std::string cell;
            std::vector<double> values;
            while (std::getline(fields, cell, ',')) values.push_back(std::strtod(cell.c_str(), nullptr));
            if (static_cast<int>(values.size()) != m + 1)
                throw cdprkit::Error(std::string(argv[2]) + ": line " + std::to_string(row) + ": expected t and " +
                                     std::to_string(m) + " lengths");
            times.push_back(values[0]);
            lengths.insert(lengths.end(), values.begin() + 1, values.end());
        }
        const std::size_t n = times.size();
        std::vector<cdprkit::Result> results(n);
        for (auto& r : results) r.reason.reserve(256);  // so that copying a reason allocates nothing

        cdprkit::Tracker tracker = bundle.tracker(max_speed, max_angular_speed);
        std::vector<double> call_s(n);  // each call as the controller sees it
        long after_first = 0;
        for (std::size_t k = 0; k < n; ++k) {
            const auto start = std::chrono::steady_clock::now();
            counting = true;
            if (track)
                tracker.solve(&lengths[k * m], times[k], results[k]);
            else
                bundle.solve(&lengths[k * m], results[k]);
            counting = false;
            call_s[k] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            if (k == 0) after_first = allocations.load();
        }

        for (std::size_t k = 0; k < n; ++k) {
            const cdprkit::Result& r = results[k];
            std::printf("%zu %s", k, cdprkit::status_name(r.status));
            for (double v : r.position) std::printf(" %.17g", v);
            for (double v : r.rotation) std::printf(" %.17g", v);
            for (double v : r.position_min) std::printf(" %.17g", v);
            for (double v : r.position_max) std::printf(" %.17g", v);
            std::printf(" %s %ld %.3f %.3f %d %d %.17g\n", r.tracked ? "tracked" : "-", r.boxes, r.time_s * 1e6,
                        call_s[k] * 1e6, r.worst_cable, r.injective ? 1 : 0, r.max_residual);
        }
        std::printf("# allocations: %ld in the first solve, %ld in the %zu solves after it\n", after_first,
                    allocations.load() - after_first, n ? n - 1 : 0);
    } catch (const cdprkit::Error& exc) {
        std::fprintf(stderr, "error: %s\n", exc.what());
        return 1;
    }
    return 0;
}
