// The viewer's decoders of what the controller, its sensors and seg serve publish
// (lcm/client_decode.h): real messages decode whole; truncated buffers, lengths and counts that
// do not fit, trailing bytes and an image that is not width × height are refused with the field
// named, never a throw.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "robdvt/lcm/client_decode.h"

namespace robdvt {
namespace {

template <typename Message>
std::vector<unsigned char> encoded(const Message& message) {
  std::vector<unsigned char> buffer(static_cast<std::size_t>(message.getEncodedSize()));
  EXPECT_EQ(message.encode(buffer.data(), 0, static_cast<int>(buffer.size())),
            static_cast<int>(buffer.size()));
  return buffer;
}

robdvt_lcm::controller_status_t status() {
  robdvt_lcm::controller_status_t message{};
  message.mode = "INTERACT";
  message.phase = "guiding";
  message.controller = "proposed";
  message.command_rejection = "";
  message.path_rejection = "path rejected: joint 7 at s 0.4";
  message.s = 0.25;
  message.f_d = 3.5;
  message.pedal_pressed = true;
  message.dropped_pedal_messages = 7;
  return message;
}

robdvt_lcm::us_frame_t frame(int width, int height) {
  robdvt_lcm::us_frame_t message{};
  message.width = width;
  message.height = height;
  message.image_size = width * height;
  message.image.assign(static_cast<std::size_t>(width * height), 17);
  return message;
}

// Overwrites the big-endian int32 at `offset`.
void putInt32(std::vector<unsigned char>& buffer, std::size_t offset, std::uint32_t value) {
  for (int k = 0; k < 4; ++k) buffer[offset + k] = static_cast<unsigned char>(value >> (24 - 8 * k));
}

TEST(ClientDecode, RealMessagesDecodeWhole) {
  robdvt_lcm::controller_status_t got_status;
  ASSERT_FALSE(decodeControllerStatus(encoded(status()).data(), encoded(status()).size(), got_status));
  EXPECT_EQ(got_status.mode, "INTERACT");
  EXPECT_EQ(got_status.path_rejection, "path rejected: joint 7 at s 0.4");
  EXPECT_EQ(got_status.f_d, 3.5);
  EXPECT_TRUE(got_status.pedal_pressed);
  EXPECT_EQ(got_status.dropped_pedal_messages, 7);

  robdvt_lcm::us_frame_t got_frame;
  const auto bytes = encoded(frame(16, 8));
  ASSERT_FALSE(decodeUsFrame(bytes.data(), bytes.size(), got_frame));
  EXPECT_EQ(got_frame.image.size(), 128u);

  robdvt_lcm::vessel_obs_t vessel{};
  vessel.lumen_state = "open";
  vessel.centroid_px[0] = 80;
  robdvt_lcm::vessel_obs_t got_vessel;
  const auto vessel_bytes = encoded(vessel);
  ASSERT_FALSE(decodeVesselObs(vessel_bytes.data(), vessel_bytes.size(), got_vessel));
  EXPECT_EQ(got_vessel.lumen_state, "open");
  EXPECT_EQ(got_vessel.centroid_px[0], 80);

  robdvt_lcm::robot_state_t state{};
  state.q[6] = 0.5;
  robdvt_lcm::robot_state_t got_state;
  const auto state_bytes = encoded(state);
  ASSERT_FALSE(decodeRobotState(state_bytes.data(), state_bytes.size(), got_state));
  EXPECT_EQ(got_state.q[6], 0.5);
}

TEST(ClientDecode, EveryTruncationAndTrailingBytesAreRefused) {
  const auto bytes = encoded(status());
  robdvt_lcm::controller_status_t message;
  for (std::size_t size = 0; size < bytes.size(); ++size) {
    EXPECT_TRUE(decodeControllerStatus(bytes.data(), size, message)) << size << " bytes";
  }
  auto longer = bytes;
  longer.push_back(0);
  EXPECT_TRUE(decodeControllerStatus(longer.data(), longer.size(), message));
}

TEST(ClientDecode, AStringLengthThatDoesNotFitNamesItsField) {
  auto bytes = encoded(status());
  // The first string (mode) follows the fingerprint, utime and tick.
  for (std::uint32_t length : {0u, 0x7FFFFFFFu, 0x80000000u, 0xFFFFFFFFu}) {
    auto corrupted = bytes;
    putInt32(corrupted, 8 + 8 + 8, length);
    robdvt_lcm::controller_status_t message;
    const auto problem = decodeControllerStatus(corrupted.data(), corrupted.size(), message);
    ASSERT_TRUE(problem) << length;
    EXPECT_NE(problem->find("field 'mode'"), std::string::npos) << *problem;
  }
}

TEST(ClientDecode, AnImageCountThatDoesNotFitOrIsNotWidthTimesHeightIsRefused) {
  auto bytes = encoded(frame(16, 8));
  // image_size is the int32 right before the image bytes at the end.
  const std::size_t count_at = bytes.size() - 128 - 4;
  robdvt_lcm::us_frame_t message;
  auto huge = bytes;
  putInt32(huge, count_at, 0x7FFFFFFF);
  auto problem = decodeUsFrame(huge.data(), huge.size(), message);
  ASSERT_TRUE(problem);
  EXPECT_NE(problem->find("field 'image_size'"), std::string::npos) << *problem;

  auto mismatched = frame(16, 8);
  mismatched.width = 15;  // 15 × 8 = 120 ≠ 128 bytes sent
  const auto wrong = encoded(mismatched);
  problem = decodeUsFrame(wrong.data(), wrong.size(), message);
  ASSERT_TRUE(problem);
  EXPECT_NE(problem->find("is not width × height"), std::string::npos) << *problem;
}

// VESSEL_OBS lists every vein (nested vein_obs_t, each with a string) and the coupled columns:
// a vein count, a vein's state length or a column count that does not fit is refused, named.
TEST(ClientDecode, AVesselObservationsVeinsAndColumnsAreWalkedBeforeDecoding) {
  robdvt_lcm::vessel_obs_t vessel{};
  vessel.lumen_state = "open";
  for (const char* state : {"open", "closed"}) {
    robdvt_lcm::vein_obs_t vein{};
    vein.state = state;
    vein.area_mm2 = 12.5;
    vessel.veins.push_back(vein);
  }
  vessel.vein_count = 2;
  vessel.target_vein = 1;
  vessel.column_coupled.assign(256, true);
  vessel.column_count = 256;
  const auto bytes = encoded(vessel);
  robdvt_lcm::vessel_obs_t got;
  ASSERT_FALSE(decodeVesselObs(bytes.data(), bytes.size(), got));
  ASSERT_EQ(got.veins.size(), 2u);
  EXPECT_EQ(got.veins[1].state, "closed");
  EXPECT_EQ(got.column_coupled.size(), 256u);
  for (std::size_t size = 0; size < bytes.size(); ++size) {
    EXPECT_TRUE(decodeVesselObs(bytes.data(), size, got)) << size << " bytes";
  }
  // The vein count follows the fixed fields and lumen_state ("open": 4 + 5 bytes).
  const std::size_t count_at = 8 + 8 + 8 + 1 + 2 * 8 + 3 * 8 + 8 + 8 + 3 * 8 + 4 * 8 + 8 + 8 + 8 + 4 + 5 +
                               4 * 8 + 4 + 8;
  for (std::uint32_t count : {0x7FFFFFFFu, 0x80000000u, 3u}) {
    auto corrupted = bytes;
    putInt32(corrupted, count_at, count);
    const auto problem = decodeVesselObs(corrupted.data(), corrupted.size(), got);
    ASSERT_TRUE(problem) << count;
  }
  auto huge = bytes;
  putInt32(huge, count_at, 0x7FFFFFFF);
  EXPECT_NE(decodeVesselObs(huge.data(), huge.size(), got)->find("field 'vein_count'"), std::string::npos);
  // The first vein's state length: after its fixed fields.
  auto bad_state = bytes;
  putInt32(bad_state, count_at + 4 + 8 + 2 * 8 + 3 * 8 + 8 + 8, 0xFFFFFFFFu);
  EXPECT_NE(decodeVesselObs(bad_state.data(), bad_state.size(), got)->find("field 'veins.state'"),
            std::string::npos);
  // The column count is the int32 right before the 256 column bytes at the end.
  auto bad_columns = bytes;
  putInt32(bad_columns, bytes.size() - 256 - 4, 0x80000000u);
  EXPECT_NE(decodeVesselObs(bad_columns.data(), bad_columns.size(), got)->find("field 'column_count'"),
            std::string::npos);
}

}  // namespace
}  // namespace robdvt
