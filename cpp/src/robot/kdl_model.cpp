#include "robdvt/robot/kdl_model.h"

#include <cassert>
#include <filesystem>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>

#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <urdf_parser/urdf_parser.h>

namespace robdvt {
namespace {

constexpr double kGravity = 9.81;  // m/s², along −z_B

Eigen::Isometry3d toIsometry(const KDL::Frame& frame) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = frame.M(r, c);
    T.translation()(r) = frame.p(r);
  }
  return T;
}

bool isFixed(const KDL::Segment& segment) {
  return segment.getJoint().getType() == KDL::Joint::Fixed;
}

// Inertia of the subtree hanging from `element` (its segment and all descendants), in the tip
// frame of the segment it hangs from. Throws if a joint in it can move.
KDL::RigidBodyInertia rigidSubtreeInertia(const KDL::SegmentMap::const_iterator& element,
                                          const std::string& urdf_path) {
  const KDL::Segment& segment = GetTreeElementSegment(element->second);
  if (!isFixed(segment)) {
    throw std::runtime_error("KdlModel: " + urdf_path + ": link '" + segment.getName() +
                             "' is off the chain but has a moving joint");
  }
  KDL::RigidBodyInertia inertia = segment.getInertia();
  for (const auto& child : GetTreeElementChildren(element->second)) {
    inertia = inertia + rigidSubtreeInertia(child, urdf_path);
  }
  return segment.pose(0.0) * inertia;
}

// The chain with every rigidly attached off-chain subtree folded into the link it hangs from.
KDL::Chain foldOffChainInertia(const KDL::Tree& tree, const KDL::Chain& chain,
                               const std::string& urdf_path) {
  std::set<std::string> on_chain;
  for (const auto& segment : chain.segments) on_chain.insert(segment.getName());
  const KDL::SegmentMap& segments = tree.getSegments();
  KDL::Chain folded;
  for (const auto& segment : chain.segments) {
    KDL::RigidBodyInertia inertia = segment.getInertia();
    for (const auto& child : GetTreeElementChildren(segments.at(segment.getName()))) {
      if (on_chain.count(child->first) > 0) continue;
      inertia = inertia + rigidSubtreeInertia(child, urdf_path);
    }
    folded.addSegment(KDL::Segment(segment.getName(), segment.getJoint(), segment.getFrameToTip(),
                                   inertia));
  }
  return folded;
}

// T_F_X for the flange and every link rigidly attached below it.
void collectRigidFrames(const KDL::SegmentMap::const_iterator& element,
                        const Eigen::Isometry3d& T_F_X,
                        std::map<std::string, Eigen::Isometry3d>& frames) {
  frames.emplace(element->first, T_F_X);
  for (const auto& child : GetTreeElementChildren(element->second)) {
    const KDL::Segment& segment = GetTreeElementSegment(child->second);
    if (isFixed(segment)) collectRigidFrames(child, T_F_X * toIsometry(segment.pose(0.0)), frames);
  }
}

}  // namespace

struct KdlModel::Impl {
  Impl(const std::string& path, KDL::Chain folded)
      : urdf_path(path),
        chain(std::move(folded)),
        fk_solver(chain),
        jac_solver(chain),
        dyn_solver(chain, KDL::Vector(0.0, 0.0, -kGravity)),
        q(kDof),
        dq(kDof),
        torques(kDof),
        jac(kDof),
        mass(kDof) {}

  void setJoints(const Vector7d& q_in) { q.data = q_in; }  // same size: no allocation

  std::string urdf_path;
  KDL::Chain chain;  // the solvers below keep a reference to it: Impl never moves
  std::map<std::string, Eigen::Isometry3d> flange_to_frame;
  Eigen::Isometry3d tip_to_flange = Eigen::Isometry3d::Identity();  // T_P_F
  KDL::ChainFkSolverPos_recursive fk_solver;
  KDL::ChainJntToJacSolver jac_solver;
  KDL::ChainDynParam dyn_solver;
  KDL::JntArray q;
  KDL::JntArray dq;
  KDL::JntArray torques;
  KDL::Jacobian jac;
  KDL::JntSpaceInertiaMatrix mass;
  KDL::Frame frame;
};

KdlModel::KdlModel(const std::string& urdf_path, const std::string& base_link,
                   const std::string& tip_link, const std::string& flange_link) {
  if (!std::filesystem::is_regular_file(urdf_path)) {
    throw std::runtime_error("KdlModel: URDF file not found: " + urdf_path);
  }
  const urdf::ModelInterfaceSharedPtr urdf_model = urdf::parseURDFFile(urdf_path);
  KDL::Tree tree;
  if (!urdf_model || !kdl_parser::treeFromUrdfModel(*urdf_model, tree)) {
    throw std::runtime_error("KdlModel: cannot parse URDF file: " + urdf_path);
  }
  const KDL::SegmentMap& segments = tree.getSegments();
  for (const std::string& link : {base_link, tip_link, flange_link}) {
    if (segments.count(link) == 0) {
      throw std::runtime_error("KdlModel: " + urdf_path + ": no link named '" + link + "'");
    }
  }
  KDL::Chain chain;
  if (!tree.getChain(base_link, tip_link, chain) || chain.getNrOfJoints() != kDof) {
    throw std::runtime_error("KdlModel: " + urdf_path + ": no " + std::to_string(kDof) +
                             "-joint chain from '" + base_link + "' to '" + tip_link + "'");
  }
  impl_ = std::make_unique<Impl>(urdf_path, foldOffChainInertia(tree, chain, urdf_path));
  collectRigidFrames(segments.find(flange_link), Eigen::Isometry3d::Identity(),
                     impl_->flange_to_frame);
  impl_->tip_to_flange = flangeToFrame(tip_link).inverse();
}

KdlModel::~KdlModel() = default;
KdlModel::KdlModel(KdlModel&&) noexcept = default;
KdlModel& KdlModel::operator=(KdlModel&&) noexcept = default;

// The KDL calls below only fail on size mismatches, which the fixed kDof sizes rule out.
void KdlModel::pose(const Vector7d& q, Eigen::Isometry3d& T_B_P) {
  impl_->setJoints(q);
  [[maybe_unused]] const int status = impl_->fk_solver.JntToCart(impl_->q, impl_->frame);
  assert(status >= 0);
  T_B_P = toIsometry(impl_->frame);
}

void KdlModel::flangePose(const Vector7d& q, Eigen::Isometry3d& T_B_F) {
  pose(q, T_B_F);
  T_B_F = T_B_F * impl_->tip_to_flange;
}

void KdlModel::jacobian(const Vector7d& q, Jacobian& J) {
  impl_->setJoints(q);
  [[maybe_unused]] const int status = impl_->jac_solver.JntToJac(impl_->q, impl_->jac);
  assert(status >= 0);
  J = impl_->jac.data;
}

void KdlModel::massMatrix(const Vector7d& q, Matrix7d& M) {
  impl_->setJoints(q);
  [[maybe_unused]] const int status = impl_->dyn_solver.JntToMass(impl_->q, impl_->mass);
  assert(status >= 0);
  M = impl_->mass.data;
}

void KdlModel::coriolis(const Vector7d& q, const Vector7d& dq, Vector7d& c) {
  impl_->setJoints(q);
  impl_->dq.data = dq;
  [[maybe_unused]] const int status =
      impl_->dyn_solver.JntToCoriolis(impl_->q, impl_->dq, impl_->torques);
  assert(status >= 0);
  c = impl_->torques.data;
}

void KdlModel::gravity(const Vector7d& q, Vector7d& g) {
  impl_->setJoints(q);
  [[maybe_unused]] const int status = impl_->dyn_solver.JntToGravity(impl_->q, impl_->torques);
  assert(status >= 0);
  g = impl_->torques.data;
}

Eigen::Isometry3d KdlModel::flangeToFrame(const std::string& frame) const {
  const auto it = impl_->flange_to_frame.find(frame);
  if (it == impl_->flange_to_frame.end()) {
    throw std::runtime_error("KdlModel: " + impl_->urdf_path + ": '" + frame +
                             "' is not a frame rigidly attached to the flange");
  }
  return it->second;
}

const std::string& KdlModel::urdfPath() const { return impl_->urdf_path; }

}  // namespace robdvt
