// Typed controller parameters (config/controller.yaml), loaded and validated once at start-up.
// Every field has a default; the defaults are the values in config/controller.yaml. The control
// period is the robot's (RobotInterface::period()), not a parameter.
#pragma once

#include <string>

#include "robdvt/control/cartesian_impedance.h"
#include "robdvt/control/force_law.h"
#include "robdvt/control/joint_impedance.h"
#include "robdvt/control/motion_reference.h"
#include "robdvt/control/path_offset_limiter.h"
#include "robdvt/control/payload_compensation.h"
#include "robdvt/control/virtual_fixture.h"
#include "robdvt/loop/lockstep_gate.h"
#include "robdvt/path/path_model_validation.h"
#include "robdvt/robot/joint_limits.h"
#include "robdvt/robot/path_reachability.h"

namespace robdvt {

// Limits the state machine enforces whatever the commanded motion (ExamStateMachine, docs/safety.md's
// safety section).
struct SafetyParams {
  double max_contact_force = 15.0;       // N, norm of the payload-compensated F/T force: RETRACT
  double max_scan_speed = 0.030;         // m/s along the path (SWEEP, lift-off from the skin)
  double max_contact_probe_speed = 0.05; // m/s, measured probe speed in contact phases: RETRACT
  double max_free_probe_speed = 0.125;   // m/s, measured probe speed anywhere: FAULT
  WorkspaceBox workspace;                // probe must stay inside during contact modes
  double retract_distance = 0.05;        // m along −z_P
  double commander_timeout = 0.5;        // s of robot time without the owner's heartbeat
  double joint_limit_margin = 0.03;      // rad: a joint this close to a position limit faults
  double tracking_position = 0.005;      // m, probe off its reference across z_P, in contact
  double tracking_orientation = 0.0873;  // rad (5°), in contact
  double land_timeout = 10.0;            // s from engaging to settled
  double land_max_travel = 0.04;         // m of descent along z_P while landing
  double arrival_position = 0.001;       // m: MOVE/RETRACT arrived within this of the target
  double arrival_orientation = 0.0175;   // rad (1°)
  double arrival_timeout = 2.0;          // s after the reference ends: not arrived → fault
};

// How a contact mode starts from wherever the probe is (continuity in and near contact).
struct ApproachParams {
  double engage_lateral = 0.005;         // m: closer than this to the path's normal line ...
  double engage_orientation = 0.0873;    // rad: ... and this to its orientation: engage at once
  double hover_height = 0.01;            // m above the skin where a landing starts
  double lift_acceleration = 1.0;        // m/s² of lift-off and RETRACT references
  double offset_speed = 0.005;           // m/s at which an engaged lateral offset is removed
  double offset_angular_speed = 0.0873;  // rad/s at which an engaged orientation offset is removed
  double max_force_rate = 5.0;           // N/s: f_d ramps to a new value in contact
};

// INTERACT: the 6D path virtual fixture (paper Sec. IV-B) on the contact controller (HFMC).
struct InteractParams {
  VirtualFixtureParams fixture;    // Eq. 7–8
  // K_p^c in INTERACT (diagonal in P), stiff across the path so that the hand cannot push the
  // probe off it: 15 000 N/m holds a 10 N push within 0.67 mm; z_P keeps the contact stiffness
  // the force law is tuned for. Damping from damping_ratio (unit-mass rule).
  CartesianImpedanceGains gains;
  double stiffness_ramp = 0.5;     // s from the contact gains to these on entering INTERACT
  double pedal_timeout = 0.3;      // s of robot time without a PEDAL message: released
};

// TARE, in free space only (TareMode): hold still for settle_time, then average the
// payload-compensated F/T wrench over window; the mean becomes the offset subtracted from every
// later reading. With the default sensor (0.02 N white noise at 1 kHz) the mean of a 0.5 s window
// is within 0.001 N (1σ) of the bias; the bias drifts ~0.004 N meanwhile. Contact is judged
// once the hold has had settle_time (a moving joint's friction reads as external force, up to
// ~2 N as a RETRACT ends), from the joint-torque estimate low-passed at contact_bandwidth (at
// rest its raw ticks reach 1.0-1.3 N near the arm's far end, against f_low = 1 N; low-passed
// at 3 Hz, 0.36 N).
struct TareParams {
  double settle_time = 0.2;        // s
  double window = 0.5;             // s
  double contact_bandwidth = 3.0;  // Hz
};

struct ControllerConfig {
  JointImpedanceGains hold;                // HOLD: joint impedance about the held configuration
  CartesianImpedanceGains move;            // MOVE: Cartesian impedance of P + null space
  MotionLimits move_limits;                // MOVE reference limits
  double tau_rate_max = 1000.0;            // N·m/s, safety filter (Franka's limit)
  LimitAvoidanceParams limit_avoidance;    // null-space repulsion from joint limits

  // Contact modes (LAND, SWEEP): hybrid force/motion control, paper Sec. III.
  CartesianImpedanceGains contact;         // K_p^c, K_d^c (ζ = 0.8), null space K_p^q
  ForceLawParams force_law;                // Eq. 2–3 and the baselines' parameters
  ContactFilterParams contact_filter;      // Eq. 4
  double approach_speed = 0.015;           // v_0 of Eq. 5, m/s
  LandingLaw landing_law = LandingLaw::kSpringLead;  // how LAND lands (force_law.h)
  TrackingLaw tracking_law = TrackingLaw::kPaper;  // how a changing f_d is followed
  StiffnessEstimatorParams stiffness_estimate;       // k̂_e for the feed-forward of ḟ_d
  double impedance_axis_stiffness = 100.0; // impedance baseline: N/m along z_P
  double impedance_offset = 0.006;         // impedance baseline: path pushed into the skin, m
  double settle_error = 0.3;               // LAND is done once |e_f| < settle_error (N) ...
  double settle_time = 0.5;                // ... for settle_time (s)
  Payload payload;                         // what hangs on the F/T sensor (probe + camera)
  TareParams tare;
  ApproachParams approach;
  ReachabilityParams reachability;         // checked when a path model is accepted
  InteractParams interact;                 // INTERACT (config section virtual_fixture)
  LockstepParams lockstep;                 // robdvt_controller --lockstep only
  // The contact modes' path offset (PATH_OFFSET, the ultrasound servo): its rate and total, as
  // the controller limits them (control/path_offset_limiter.h).
  PathOffsetLimits path_offset;

  SafetyParams safety;
};

ControllerConfig defaultControllerConfig();

// Throws ConfigError naming the file and field on any bad value or unknown field.
ControllerConfig loadControllerConfig(const std::string& path);

}  // namespace robdvt
