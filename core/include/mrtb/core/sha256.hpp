// SHA-256 (FIPS 180-4): the content hash recorded for the files a run loads (an allocator plugin's
// shared library), so that results name the exact build they came from.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace mrtb {

class Sha256 {
 public:
  Sha256();
  void update(const void* data, size_t n);
  void update(std::string_view s) { update(s.data(), s.size()); }
  // The digest as 64 lowercase hex digits; the object is spent afterwards.
  std::string hex();

 private:
  void block(const uint8_t* p);
  std::array<uint32_t, 8> h_;
  std::array<uint8_t, 64> buf_{};
  size_t used_ = 0;
  uint64_t bytes_ = 0;
};

inline std::string sha256_hex(std::string_view s) {
  Sha256 h;
  h.update(s);
  return h.hex();
}

// The SHA-256 of everything readable from the open file descriptor `fd` (from its current offset);
// false with errno set when a read fails.
bool sha256_fd(int fd, std::string& hex);

}  // namespace mrtb
