// SHA-256 (FIPS 180-4), small and self-contained, for the bundle checksums (cdprkit/bundle:
// every file listed in manifest.json). Checked against hashlib and the NIST vectors in the tests.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace cdprkit {

class Sha256 {
  public:
    Sha256() { reset(); }
    void reset();
    void update(const void* data, std::size_t size);
    // Lower-case hex of the digest of everything given since the last reset (as hashlib's hexdigest).
    std::string hexdigest();

  private:
    void block(const unsigned char* p);
    std::uint32_t h_[8];
    unsigned char buffer_[64];
    std::size_t used_ = 0;     // bytes in buffer_
    std::uint64_t total_ = 0;  // bytes given
};

// hex sha256 of bytes / of a file's contents (throws std::runtime_error when it cannot be read).
std::string sha256_hex(const void* data, std::size_t size);
std::string sha256_file(const std::string& path);

}  // namespace cdprkit
