#include "robdvt/lcm/path_model_lcm.h"

#include <climits>
#include <stdexcept>

#include "robdvt/lcm/lcm_decode.h"
#include "robdvt/path/path_model_validation.h"

namespace robdvt {
namespace {

using Rows = std::vector<std::vector<double>>;

// Rows of any shape are kept as they are: a mismatch with the count shows up in validation.
void toAxisMajor(const Rows& rows, std::vector<double>& weights) {
  weights.clear();
  for (const auto& row : rows) weights.insert(weights.end(), row.begin(), row.end());
}

void fromAxisMajor(const std::vector<double>& weights, int count, Rows& rows) {
  rows.resize(3);
  for (int axis = 0; axis < 3; ++axis) {
    rows[axis].assign(weights.begin() + axis * count, weights.begin() + (axis + 1) * count);
  }
}

std::optional<std::string> checkEncodedLayout(const void* buffer, std::size_t size) {
  const std::string truncated = "path_model_t: truncated (" + std::to_string(size) + " bytes)";
  if (size > static_cast<std::size_t>(INT_MAX)) return "path_model_t: " + std::to_string(size) + " bytes is too long";
  EncodedReader reader(buffer, size);
  if (!reader.skip(8 + 8 + 8)) return truncated;  // fingerprint, utime, model_id
  std::int32_t source_length = 0;
  if (!reader.int32(source_length)) return truncated;
  if (source_length < 1 || source_length > kPathMaxSourceLength + 1) {
    return "path_model_t: field 'source': encoded length " + std::to_string(source_length) + " is outside [1, " +
           std::to_string(kPathMaxSourceLength + 1) + "]";
  }
  if (!reader.skip(static_cast<std::size_t>(source_length)) || !reader.skip(8 + 8)) return truncated;
  for (const char* field : {"n_position_kernels", "n_orientation_kernels"}) {
    std::int32_t count = 0;
    if (!reader.int32(count)) return truncated;
    if (count < 0 || count > kPathMaxKernels) {
      return std::string("path_model_t: field '") + field + "': " + std::to_string(count) + " is outside [0, " +
             std::to_string(kPathMaxKernels) + "]";
    }
    if (!reader.skip(8 + 8 + 3 * 8 * static_cast<std::size_t>(count))) return truncated;  // h, theta, weights
  }
  if (!reader.skip(4 * 3 * 8 + 4 * 8)) return truncated;  // x0, xg, eq0, eqg, qg
  if (!reader.skip(8 + 8 + 32)) return truncated;         // auth_sender, auth_counter, auth_mac
  return std::nullopt;
}

}  // namespace

std::optional<std::string> decodePathModelMessage(const void* buffer, std::size_t size, PathModelData& data) {
  if (auto problem = checkEncodedLayout(buffer, size)) return problem;
  robdvt_lcm::path_model_t message;
  if (auto problem = decodeLcmMessage(buffer, size, message, "path_model_t")) return problem;
  data = pathModelDataFromLcm(message);
  return std::nullopt;
}

PathModelData pathModelDataFromLcm(const robdvt_lcm::path_model_t& message) {
  PathModelData data;
  data.id = message.model_id;
  data.source = message.source;
  data.path_length = message.path_length;
  data.modulation_a = message.modulation_a;
  data.position_kernels = {message.n_position_kernels, message.position_kernel_h, message.position_kernel_theta};
  data.orientation_kernels = {message.n_orientation_kernels, message.orientation_kernel_h,
                              message.orientation_kernel_theta};
  toAxisMajor(message.weights_position, data.weights_position);
  toAxisMajor(message.weights_orientation, data.weights_orientation);
  data.x0 = Eigen::Vector3d(message.x0[0], message.x0[1], message.x0[2]);
  data.xg = Eigen::Vector3d(message.xg[0], message.xg[1], message.xg[2]);
  data.eq0 = Eigen::Vector3d(message.eq0[0], message.eq0[1], message.eq0[2]);
  data.eqg = Eigen::Vector3d(message.eqg[0], message.eqg[1], message.eqg[2]);
  data.qg = Eigen::Vector4d(message.qg[0], message.qg[1], message.qg[2], message.qg[3]);
  return data;
}

robdvt_lcm::path_model_t pathModelDataToLcm(const PathModelData& data, std::int64_t utime) {
  if (const auto problem = checkPathModelStructure(data)) throw std::invalid_argument(*problem);
  robdvt_lcm::path_model_t message;
  message.utime = utime;
  message.model_id = data.id;
  message.source = data.source;
  message.path_length = data.path_length;
  message.modulation_a = data.modulation_a;
  message.n_position_kernels = data.position_kernels.count;
  message.position_kernel_h = data.position_kernels.h;
  message.position_kernel_theta = data.position_kernels.theta;
  fromAxisMajor(data.weights_position, data.position_kernels.count, message.weights_position);
  message.n_orientation_kernels = data.orientation_kernels.count;
  message.orientation_kernel_h = data.orientation_kernels.h;
  message.orientation_kernel_theta = data.orientation_kernels.theta;
  fromAxisMajor(data.weights_orientation, data.orientation_kernels.count, message.weights_orientation);
  for (int i = 0; i < 3; ++i) {
    message.x0[i] = data.x0[i];
    message.xg[i] = data.xg[i];
    message.eq0[i] = data.eq0[i];
    message.eqg[i] = data.eqg[i];
  }
  for (int i = 0; i < 4; ++i) message.qg[i] = data.qg[i];
  return message;
}

}  // namespace robdvt
