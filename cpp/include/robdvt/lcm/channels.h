// The LCM channels of robdvt (docs/design.md "LCM"), named once: the controller, the simulated
// sensors and, through robdvt._core.channels, every Python process use these.
#pragma once

namespace robdvt {

inline constexpr const char* kRobotStateChannel = "ROBOT_STATE";              // robot_state_t, 1 kHz
inline constexpr const char* kControllerStatusChannel = "CONTROLLER_STATUS";  // controller_status_t
inline constexpr const char* kExamCommandChannel = "EXAM_COMMAND";            // exam_command_t
inline constexpr const char* kPathModelChannel = "PATH_MODEL";                // path_model_t
inline constexpr const char* kUsFrameChannel = "US_FRAME";                    // us_frame_t, 30 Hz
inline constexpr const char* kCameraRgbdChannel = "CAMERA_RGBD";              // rgbd_frame_t
inline constexpr const char* kCameraRequestChannel = "CAMERA_REQUEST";        // camera_request_t
inline constexpr const char* kVesselObsChannel = "VESSEL_OBS";                // vessel_obs_t
inline constexpr const char* kPedalChannel = "PEDAL";                         // pedal_t, 10 Hz + on change
inline constexpr const char* kSimOperatorWrenchChannel = "SIM_OPERATOR_WRENCH";  // wrench_t, >= 100 Hz
inline constexpr const char* kExamEventChannel = "EXAM_EVENT";                // exam_event_t
inline constexpr const char* kLockstepAckChannel = "LOCKSTEP_ACK";            // lockstep_ack_t
inline constexpr const char* kPathOffsetChannel = "PATH_OFFSET";                // path_offset_t, ≤ 30 Hz
inline constexpr const char* kPhantomTruthChannel = "PHANTOM_TRUTH";          // phantom_truth_t, sim truth

}  // namespace robdvt
