// SHA-256: the FIPS 180-4 test vectors, every split of the input into update() calls, and a file hashed
// through its descriptor against coreutils' sha256sum.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "mrtb/core/sha256.hpp"

using namespace mrtb;

TEST(Sha256, StandardVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklmnopqrlmnopqrs"
                       "mnopqrstnopqrstu"),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, AnySplitOfTheInputGivesTheSameDigest) {
  std::string s;
  for (int i = 0; i < 300; ++i) s += char(i * 7 + 3);
  const std::string want = sha256_hex(s);
  for (size_t cut = 0; cut <= s.size(); cut += 13) {
    Sha256 h;
    h.update(s.substr(0, cut));
    h.update(s.substr(cut));
    EXPECT_EQ(h.hex(), want) << cut;
  }
  Sha256 bytewise;
  for (char ch : s) bytewise.update(&ch, 1);
  EXPECT_EQ(bytewise.hex(), want);
}

TEST(Sha256, FileDescriptorAgreesWithSha256sum) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("mrtb-sha256-" + std::to_string(::getpid()))).string();
  {
    std::ofstream f(path, std::ios::binary);
    for (int i = 0; i < 200000; ++i) f << char(i % 251) << i;
  }
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  std::string got;
  ASSERT_TRUE(sha256_fd(fd, got));
  ::close(fd);
  FILE* p = ::popen(("sha256sum " + path).c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[65] = {};
  ASSERT_EQ(std::fread(buf, 1, 64, p), 64u);
  ::pclose(p);
  std::filesystem::remove(path);
  EXPECT_EQ(got, std::string(buf, 64));
}
