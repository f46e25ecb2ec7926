#include "robdvt/lcm/client_decode.h"

#include "robdvt/lcm/lcm_decode.h"

namespace robdvt {
namespace {

constexpr std::size_t kFingerprint = 8;

}  // namespace

std::optional<std::string> decodeControllerStatus(const void* data, std::size_t size,
                                                  robdvt_lcm::controller_status_t& message) {
  constexpr const char* kType = "robdvt_lcm.controller_status_t";
  // The layout of lcmtypes/controller_status_t.lcm up to its last string.
  EncodedReader reader(data, size);
  if (!reader.skip(kFingerprint + 8 + 8)) return reader.truncated(kType);  // utime, tick
  for (const char* field : {"mode", "phase", "controller"}) {
    if (auto problem = reader.string(kType, field)) return problem;
  }
  // owner_id … rejected_command_id: 19 int64/double, 2 booleans, 2 double[3].
  if (!reader.skip(8 + 8 + 1 + 8 + 1 + 8 + 6 * 8 + 3 * 8 + 3 * 8 + 9 * 8)) {
    return reader.truncated(kType);
  }
  if (auto problem = reader.string(kType, "command_rejection")) return problem;
  if (!reader.skip(8 + 8)) return reader.truncated(kType);  // rejected_paths, rejected_path_id
  if (auto problem = reader.string(kType, "path_rejection")) return problem;
  return decodeLcmMessage(data, size, message, kType);
}

std::optional<std::string> decodeRobotState(const void* data, std::size_t size,
                                            robdvt_lcm::robot_state_t& message) {
  return decodeLcmMessage(data, size, message, "robdvt_lcm.robot_state_t");
}

std::optional<std::string> decodeUsFrame(const void* data, std::size_t size,
                                         robdvt_lcm::us_frame_t& message) {
  constexpr const char* kType = "robdvt_lcm.us_frame_t";
  EncodedReader reader(data, size);
  // utime, index, width, height, footprint, depth, position, orientation, force, in_contact.
  if (!reader.skip(kFingerprint + 8 + 8 + 4 + 4 + 8 + 8 + 3 * 8 + 4 * 8 + 8 + 1)) {
    return reader.truncated(kType);
  }
  std::int32_t count = 0;
  if (auto problem = reader.counted(kType, "image_size", 1, count)) return problem;
  if (auto problem = decodeLcmMessage(data, size, message, kType)) return problem;
  if (message.width < 0 || message.height < 0 ||
      static_cast<std::int64_t>(message.width) * message.height != message.image_size) {
    return std::string(kType) + ": field 'image_size': " + std::to_string(message.image_size) +
           " is not width × height (" + std::to_string(message.width) + " × " +
           std::to_string(message.height) + ")";
  }
  return std::nullopt;
}

std::optional<std::string> decodeVesselObs(const void* data, std::size_t size,
                                           robdvt_lcm::vessel_obs_t& message) {
  constexpr const char* kType = "robdvt_lcm.vessel_obs_t";
  EncodedReader reader(data, size);
  // utime, frame_index, found, centroid_px, centroid_b, lumen_area_mm2, confidence, position,
  // orientation, force, latency_ms, dropped.
  if (!reader.skip(kFingerprint + 8 + 8 + 1 + 2 * 8 + 3 * 8 + 8 + 8 + 3 * 8 + 4 * 8 + 8 + 8 + 8)) {
    return reader.truncated(kType);
  }
  if (auto problem = reader.string(kType, "lumen_state")) return problem;
  // state_probability, rate_divisor, cpu_share; then the veins (lcmtypes/vein_obs_t.lcm, nested
  // without a fingerprint): utime, centroid_px, centroid_b, area_mm2, confidence, state,
  // coupling, artery_share, pulsatility, track.
  if (!reader.skip(4 * 8 + 4 + 8)) return reader.truncated(kType);
  constexpr std::size_t kVeinFixedBytes = 8 + 2 * 8 + 3 * 8 + 8 + 8 + 4 * 8;
  std::int32_t veins = 0;
  if (auto problem = reader.counted(kType, "vein_count", kVeinFixedBytes + 4 + 1, veins)) return problem;
  for (std::int32_t i = 0; i < veins; ++i) {
    if (!reader.skip(8 + 2 * 8 + 3 * 8 + 8 + 8)) return reader.truncated(kType);
    if (auto problem = reader.string(kType, "veins.state")) return problem;
    if (!reader.skip(4 * 8)) return reader.truncated(kType);
  }
  // target_vein, artery_found, artery_centroid_px, artery_centroid_b, artery_area_mm2,
  // artery_confidence, coupling_quality; then the coupled columns.
  if (!reader.skip(4 + 1 + 2 * 8 + 3 * 8 + 8 + 8 + 8)) return reader.truncated(kType);
  std::int32_t columns = 0;
  if (auto problem = reader.counted(kType, "column_count", 1, columns)) return problem;
  return decodeLcmMessage(data, size, message, kType);
}

}  // namespace robdvt
