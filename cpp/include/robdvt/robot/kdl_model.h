// Kinematics and rigid-body dynamics of the Panda + probe tool, from models/panda/panda.urdf
// (urdfdom + kdl_parser + orocos KDL).
//
// Frames (docs/design.md): B = panda_link0 (base), F = panda_link8 (flange), P = probe_tcp (centre of
// the transducer face, z_P into the tissue). Tool frames rigidly attached to the flange
// (ft_sensor = S, probe, probe_tcp = P, camera_link, camera_optical = C, handle) are known by name.
// Units: m, rad, kg, N, N·m; gravity 9.81 m/s² along −z_B.
//
// The KDL chain runs panda_link0 → probe_tcp. Bodies off that chain but rigidly fixed to one of
// its links (camera on the probe, handle on the flange) are folded into that link's inertia, so
// the dynamics are those of the whole robot + tool tree, as in the MJCF.
//
// Real-time safety: the constructor and flangeToFrame() allocate and may throw. pose(),
// flangePose(), jacobian(), massMatrix(), coriolis() and gravity() run preallocated KDL solvers
// on preallocated arrays: no allocation, no locks, no I/O — real-time safe. An instance is not
// thread-safe (the solvers keep scratch state): give each thread its own.
#pragma once

#include <memory>
#include <string>

#include "robdvt/core/types.h"

namespace robdvt {

class KdlModel {
 public:
  // Loads the URDF and builds the chain base_link → tip_link. Throws std::runtime_error naming
  // the file or link when the file is missing or unparsable, a link is absent, the chain does
  // not have kDof joints, or tip_link is not rigidly attached to flange_link.
  explicit KdlModel(const std::string& urdf_path, const std::string& base_link = "panda_link0",
                    const std::string& tip_link = "probe_tcp",
                    const std::string& flange_link = "panda_link8");
  ~KdlModel();
  KdlModel(KdlModel&&) noexcept;
  KdlModel& operator=(KdlModel&&) noexcept;

  // T_B_P: pose of the tip frame P in B.
  void pose(const Vector7d& q, Eigen::Isometry3d& T_B_P);
  // T_B_F: pose of the flange F in B.
  void flangePose(const Vector7d& q, Eigen::Isometry3d& T_B_F);
  // Geometric Jacobian of P: rows linear (m/s) then angular (rad/s) velocity, both in B,
  // reference point = origin of P.
  void jacobian(const Vector7d& q, Jacobian& J);
  // Joint-space mass matrix M(q), kg·m² (no rotor inertia: MuJoCo's armature is 0 too).
  void massMatrix(const Vector7d& q, Matrix7d& M);
  // Coriolis and centrifugal torques c = C(q, dq)·dq, N·m.
  void coriolis(const Vector7d& q, const Vector7d& dq, Vector7d& c);
  // Gravity torques g(q), N·m: the torque that holds the robot still against gravity.
  void gravity(const Vector7d& q, Vector7d& g);

  // T_F_X: fixed pose of tool frame X relative to the flange. Throws std::runtime_error if X is
  // not a link rigidly attached to the flange. Not real-time safe (map look-up, may throw).
  Eigen::Isometry3d flangeToFrame(const std::string& frame) const;
  const std::string& urdfPath() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace robdvt
