// PathModelData <-> robdvt_lcm::path_model_t (channel PATH_MODEL). Not real-time (allocates).
#pragma once

#include <cstdint>

#include <robdvt_lcm/path_model_t.hpp>

#include "robdvt/path/path_model.h"

namespace robdvt {

inline constexpr const char* kPathModelChannel = "PATH_MODEL";

// The decoded message as plain arrays; validate it (validatePathModel) before use.
PathModelData pathModelDataFromLcm(const robdvt_lcm::path_model_t& message);

// Throws std::invalid_argument if `data` is malformed (checkPathModelStructure): a message with
// kernel counts that disagree with its arrays cannot be encoded.
robdvt_lcm::path_model_t pathModelDataToLcm(const PathModelData& data, std::int64_t utime);

}  // namespace robdvt
