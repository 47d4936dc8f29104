// Message sizes for the bandwidth model (netem RateConfig): payload_bytes counts every IDL field.
#include <gtest/gtest.h>

#include "mrtb/robot/message.hpp"

using namespace mrtb;

TEST(NetemRate, PayloadBytesCountEveryIdlField) {
  Message m;
  m.payload = StateMsg{{3, 4}};
  EXPECT_EQ(payload_bytes(m), 25u + 8u);
  m.payload = IntentMsg{{3, 4}, std::nullopt};
  EXPECT_EQ(payload_bytes(m), 25u + 17u);
  AcbbaEntry a;
  a.bundle_cells = {{1, 1}, {2, 2}, {3, 3}};
  m.payload = a;
  EXPECT_EQ(payload_bytes(m), 25u + 42u + 24u);
  PiEntry pe;
  m.payload = pe;
  EXPECT_EQ(payload_bytes(m), 25u + 42u);
  m.payload = PiClearPath{};
  EXPECT_EQ(payload_bytes(m), 25u + 12u);
  HipcEntry h;
  h.bundle_cells = {{1, 1}};
  m.payload = h;
  EXPECT_EQ(payload_bytes(m), 25u + 43u + 8u);
}
