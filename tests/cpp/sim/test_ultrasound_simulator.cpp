// UltrasoundSimulator against the phantom's ground truth: image geometry (^P_I T), vein blob and
// mask versus the true vein, lumen collapse with force (healthy, thrombosed, artery), no-contact
// frames, speckle fixed in tissue coordinates, the probe contact model versus MujocoWorld's, and
// the anatomy of issue 23: every vein imaged and labelled, a merging tributary, each vein's own
// collapse force, a partial thrombus's compliance, the artery's pulse, a patch without gel that
// follows the contact, and the scanner's depth and gain presets.
#include "robdvt/sim/ultrasound_simulator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "robdvt/robot/inverse_kinematics.h"
#include "robdvt/robot/joint_limits.h"
#include "robdvt/robot/kdl_model.h"
#include "robdvt/robot/panda_limits.h"
#include "robdvt/sim/mujoco_world.h"

namespace robdvt {
namespace {

const std::string kPhantomPath = std::string(ROBDVT_SOURCE_DIR) + "/models/phantoms/default.yaml";
const std::string kUrdfPath = std::string(ROBDVT_SOURCE_DIR) + "/models/panda/panda.urdf";

// Healthy and thrombosed places on the oracle path of the default phantom (thrombus t ∈ [0.55, 0.70]).
constexpr double kHealthyS[] = {0.15, 0.3, 0.45};
constexpr double kThrombusS = 0.7;

class UltrasoundTest : public ::testing::Test {
 protected:
  UltrasoundTest()
      : phantom_(Phantom::fromFile(kPhantomPath)),
        tissue_(phantom_, probeContactParams(phantom_)),
        simulator_(phantom_, tissue_) {}

  const UltrasoundFrame& at(double s, double force, double lateral = 0.0) {
    pose_ = placeProbeOnOraclePath(phantom_, tissue_, s, force, lateral, contact_);
    simulator_.simulate(pose_, contact_, frame_);
    return frame_;
  }

  // Distance from p to the vein's centre line (dense search, then local refinement).
  double distanceToVeinLine(const Eigen::Vector3d& p) const {
    double best_t = 0.0, best = std::numeric_limits<double>::infinity();
    for (int k = 0; k <= 2000; ++k) {
      const double t = k / 2000.0;
      const double d = (phantom_.veinCenter(t) - p).norm();
      if (d < best) best = d, best_t = t;
    }
    for (double step = 5e-4; step > 1e-9; step *= 0.5) {
      for (double t : {best_t - step, best_t + step}) {
        const double d = (phantom_.veinCenter(t) - p).norm();
        if (d < best) best = d, best_t = t;
      }
    }
    return best;
  }

  // Centroid (row, col) and area (pixels) of the pixels darker than `threshold` after a 3×3 box
  // filter, inside a window of half size `half_m` (m) around `center_px`.
  struct Blob {
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    int pixels = 0;
  };
  Blob darkBlob(const UltrasoundFrame& f, const Eigen::Vector2d& center_px, double half_m,
                int threshold) const {
    const UltrasoundGeometry& g = simulator_.geometry();
    const int half_r = static_cast<int>(half_m / g.rowSpacing());
    const int half_c = static_cast<int>(half_m / g.colSpacing());
    const int r0 = static_cast<int>(std::lround(center_px.x())), c0 = static_cast<int>(std::lround(center_px.y()));
    Blob blob;
    double sr = 0.0, sc = 0.0;
    for (int r = std::max(2, r0 - half_r); r <= std::min(f.height - 3, r0 + half_r); ++r) {
      for (int c = std::max(2, c0 - half_c); c <= std::min(f.width - 3, c0 + half_c); ++c) {
        int sum = 0;
        for (int dr = -1; dr <= 1; ++dr) {
          for (int dc = -1; dc <= 1; ++dc) sum += f.image[(r + dr) * f.width + c + dc];
        }
        if (sum < threshold * 9) {
          ++blob.pixels;
          sr += r;
          sc += c;
        }
      }
    }
    if (blob.pixels > 0) blob.centroid = Eigen::Vector2d(sr / blob.pixels, sc / blob.pixels);
    return blob;
  }

  double pixelDistanceM(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
    const UltrasoundGeometry& g = simulator_.geometry();
    return std::hypot((a.x() - b.x()) * g.rowSpacing(), (a.y() - b.y()) * g.colSpacing());
  }

  Phantom phantom_;
  TissueContact tissue_;
  UltrasoundSimulator simulator_;
  Pose pose_;
  TissueContactState contact_;
  UltrasoundFrame frame_;
};

TEST(UltrasoundGeometryTest, PaperMatrixMapsPixelsIntoTheProbeFrame) {
  const UltrasoundGeometry g;
  const Eigen::Matrix4d T = g.imageToProbe();
  for (const auto& [row, col] : {std::pair{0.0, 0.0}, {255.0, 255.0}, {17.5, 128.0}, {100.0, 3.0}}) {
    const Eigen::Vector3d p = (T * Eigen::Vector4d(row, col, 0.0, 1.0)).head<3>();
    EXPECT_NEAR((p - g.pixelToProbe(row, col)).norm(), 0.0, 1e-15);
    EXPECT_NEAR((g.probeToPixel(p) - Eigen::Vector2d(row, col)).norm(), 0.0, 1e-9);
  }
  EXPECT_DOUBLE_EQ(g.pixelToProbe(0, 0).y(), -0.0375 / 2);  // column 0 at −L_p/2
  EXPECT_DOUBLE_EQ(g.pixelToProbe(128, 128).y(), 0.0);      // image centre on the probe axis
  EXPECT_DOUBLE_EQ(g.pixelToProbe(256, 0).z(), 0.055);      // row H at D_img
  EXPECT_DOUBLE_EQ(T(0, 2), -1.0);                          // x_P = −k, as in the paper
}

TEST_F(UltrasoundTest, MaskCentroidAndAnechoicBlobMatchTheTrueVeinCentre) {
  for (double s : {0.15, 0.3, 0.45, 0.6, 0.85}) {
    for (double lateral : {-0.006, 0.0, 0.005}) {
      const UltrasoundFrame& f = at(s, 1.0, lateral);
      SCOPED_TRACE(::testing::Message() << "s=" << s << " lateral=" << lateral);
      ASSERT_TRUE(f.vein.visible);
      ASSERT_GT(f.mask_pixels, 100);
      EXPECT_LE(pixelDistanceM(f.mask_centroid_px, f.vein.center_px), 0.5e-3);
      EXPECT_LE((f.mask_centroid_B - f.vein.center_B).norm(), 0.5e-3);
      if (f.vein.thrombosed) continue;  // the clot fills the lumen: no anechoic blob to find
      const Blob blob = darkBlob(f, f.vein.center_px, 2.0 * f.vein.rest_radius, 30);
      ASSERT_GT(blob.pixels, 100);
      EXPECT_LE(pixelDistanceM(blob.centroid, f.vein.center_px), 0.5e-3);
    }
  }
}

TEST_F(UltrasoundTest, PixelToBaseOfTheVeinCentroidLandsOnTheTrueCentreLine) {
  // At light contact the tissue is barely displaced, so the image centroid, mapped through
  // ^B_I T = T_B_P · ^P_I T, must lie on the undeformed centre line.
  for (double s : {0.1, 0.3, 0.5, 0.7, 0.9}) {
    for (double lateral : {-0.005, 0.0, 0.007}) {
      const UltrasoundFrame& f = at(s, 0.2, lateral);
      SCOPED_TRACE(::testing::Message() << "s=" << s << " lateral=" << lateral);
      ASSERT_TRUE(f.vein.visible);
      const Eigen::Vector3d p = simulator_.geometry().pixelToBase(pose_, f.mask_centroid_px.x(),
                                                                   f.mask_centroid_px.y());
      EXPECT_LE(distanceToVeinLine(p), 0.5e-3);
      EXPECT_LE((p - f.mask_centroid_B).norm(), 1e-12);
    }
  }
}

TEST_F(UltrasoundTest, ProbeOverTheOraclePathSeesTheVeinInTheImageCentre) {
  for (double s : kHealthyS) {
    const UltrasoundFrame& f = at(s, 2.0);
    EXPECT_NEAR(f.vein.center_px.y(), 0.5 * f.width, 0.5) << "s=" << s;
    EXPECT_NEAR(f.contact_force, 2.0, 1e-6);
  }
}

TEST_F(UltrasoundTest, HealthyLumenShrinksMonotonicallyAndClosesAtCollapseForce) {
  const double collapse_force = phantom_.collapseForce();
  for (double s : kHealthyS) {
    SCOPED_TRACE(::testing::Message() << "s=" << s);
    const double rest_pixels = at(s, 0.02).mask_pixels;
    ASSERT_FALSE(frame_.vein.thrombosed);
    double previous = rest_pixels;
    for (double force = 0.25; force <= collapse_force + 1e-9; force += 0.25) {
      const UltrasoundFrame& f = at(s, force);
      EXPECT_LT(f.mask_pixels, previous) << "force " << force;
      EXPECT_LT(f.vein.area, f.vein.rest_area);
      previous = f.mask_pixels;
    }
    EXPECT_LT(at(s, collapse_force).mask_pixels, 0.1 * rest_pixels);
    EXPECT_LT(frame_.vein.area, 0.1 * frame_.vein.rest_area);
  }
}

TEST_F(UltrasoundTest, OffCentreVeinCollapsesLessThanOneUnderTheProbe) {
  const double centred = at(0.3, 2.0, 0.0).vein.collapse;
  const double off = at(0.3, 2.0, 0.008).vein.collapse;
  const double far_off = at(0.3, 2.0, 0.014).vein.collapse;
  EXPECT_NEAR(centred, 2.0 / phantom_.collapseForce(), 1e-3);
  EXPECT_LT(off, centred);
  EXPECT_LT(far_off, off);
}

TEST_F(UltrasoundTest, ThrombosedLumenStaysOpenAndShowsAnEchogenicClot) {
  const double rest_pixels = at(kThrombusS, 0.02).mask_pixels;
  ASSERT_TRUE(frame_.vein.thrombosed);
  const double open = frame_.vein.residual_open;
  const UltrasoundFrame& f = at(kThrombusS, 15.0);
  // Pixelisation of a ~600-pixel ellipse changes its count by ≲ 2 %.
  EXPECT_GE(f.mask_pixels, 0.98 * open * rest_pixels);
  EXPECT_GE(f.vein.area, open * f.vein.rest_area * (1.0 - 1e-9));
  // The clot is echogenic: the lumen is much brighter than a healthy (anechoic) one.
  double clot_sum = 0.0;
  for (std::size_t i = 0; i < f.mask.size(); ++i) clot_sum += f.mask[i] * f.image[i];
  const double clot_mean = clot_sum / f.mask_pixels;
  const UltrasoundFrame& healthy = at(kHealthyS[1], 0.5);
  double blood_sum = 0.0;
  for (std::size_t i = 0; i < healthy.mask.size(); ++i) blood_sum += healthy.mask[i] * healthy.image[i];
  EXPECT_GT(clot_mean, blood_sum / healthy.mask_pixels + 40.0);
}

TEST_F(UltrasoundTest, ArteryBarelyDeformsUnderCompression) {
  // From 2 N (the artery well inside the coupled part of the face) to the 15 N limit, at one
  // time (one phase of its pulse): it flattens by f·w / artery.collapse_force (60 N), at most 25 %.
  for (double s : {0.3, kThrombusS}) {
    SCOPED_TRACE(::testing::Message() << "s=" << s);
    const UltrasoundFrame rest = at(s, 2.0);
    const UltrasoundFrame& pressed = at(s, 15.0);
    ASSERT_TRUE(rest.artery.visible && pressed.artery.visible);
    EXPECT_GT(pressed.artery.collapse, 0.0);
    EXPECT_LE(pressed.artery.collapse, 15.0 / phantom_.spec().artery.collapse_force + 1e-12);
    EXPECT_GT(pressed.artery.area, 0.8 * rest.artery.area);
    EXPECT_LT(pressed.artery.area, rest.artery.area);
    // In the image: the same anechoic blob, within 25 % (its flattening, speckle, its bright rim).
    const double window = 1.5 * rest.artery.rest_radius;
    const Blob rest_blob = darkBlob(rest, rest.artery.center_px, window, 40);
    const Blob pressed_blob = darkBlob(pressed, pressed.artery.center_px, window, 40);
    ASSERT_GT(rest_blob.pixels, 150);
    EXPECT_NEAR(pressed_blob.pixels, rest_blob.pixels, 0.25 * rest_blob.pixels);
    EXPECT_LT(pixelDistanceM(pressed_blob.centroid, pressed.artery.center_px), 0.5e-3);
  }
}

TEST_F(UltrasoundTest, ArteryPulsesFrameToFrame) {
  // 72 bpm, ±7 % of the radius: over one beat the section's area spans (1 ± 0.07)², and frames a
  // beat apart are alike; its label follows its section (the lumen the pixels show).
  const PhantomArterySpec& artery = phantom_.spec().artery;
  const double beat = 60.0 / artery.heart_rate_bpm;
  pose_ = placeProbeOnOraclePath(phantom_, tissue_, 0.3, 2.0, 0.0, contact_);
  double smallest = 1e9, largest = 0.0;
  int fewest = 1 << 30, most = 0;
  for (int k = 0; k < 30; ++k) {
    simulator_.simulate(pose_, contact_, frame_, k * beat / 30.0);
    smallest = std::min(smallest, frame_.artery.rest_radius);
    largest = std::max(largest, frame_.artery.rest_radius);
    const int pixels = static_cast<int>(std::count(frame_.labels.begin(), frame_.labels.end(), kArteryLabel));
    fewest = std::min(fewest, pixels);
    most = std::max(most, pixels);
  }
  EXPECT_NEAR(smallest, artery.radius * (1.0 - artery.pulse), 0.01 * artery.radius);
  EXPECT_NEAR(largest, artery.radius * (1.0 + artery.pulse), 0.01 * artery.radius);
  EXPECT_GT(most, 1.2 * fewest);  // (1.07 / 0.93)² = 1.32 in area
  simulator_.simulate(pose_, contact_, frame_, 0.37);
  const double radius = frame_.artery.rest_radius;
  simulator_.simulate(pose_, contact_, frame_, 0.37 + 3 * beat);
  EXPECT_NEAR(frame_.artery.rest_radius, radius, 1e-9);
  // The veins do not pulse.
  simulator_.simulate(pose_, contact_, frame_, 0.0);
  const int vein_pixels = frame_.vein_pixels[0];
  simulator_.simulate(pose_, contact_, frame_, 0.5 * beat);
  EXPECT_EQ(frame_.vein_pixels[0], vein_pixels);
}

TEST_F(UltrasoundTest, NoContactGivesABlackImageAndAnEmptyMask) {
  at(0.3, 0.0);  // face touching, not pressing
  Pose lifted = pose_;
  lifted.position -= 0.005 * (pose_.orientation * Eigen::Vector3d::UnitZ());
  tissue_.compute(lifted.position, lifted.orientation.toRotationMatrix(), Vector6d::Zero(), contact_);
  ASSERT_FALSE(contact_.in_contact);
  simulator_.simulate(lifted, contact_, frame_);
  EXPECT_FALSE(frame_.in_contact);
  EXPECT_EQ(*std::max_element(frame_.image.begin(), frame_.image.end()), 0);
  EXPECT_EQ(frame_.mask_pixels, 0);
  EXPECT_FALSE(frame_.vein.visible);
}

TEST_F(UltrasoundTest, TissueIsCompressedByTheIndentation) {
  // The phantom base (table) stays put while the skin moves down with the face: the tissue
  // above the vein thins by the indentation's share of the layer (uniform strain).
  const UltrasoundFrame& light = at(0.3, 0.2);
  const double light_depth = light.vein.center_px.x();
  const UltrasoundFrame& hard = at(0.3, 10.0);
  EXPECT_LT(hard.vein.center_px.x(), light_depth - 5.0);
}

double correlation(const UltrasoundFrame& a, const UltrasoundFrame& b, int r0, int r1, int c0, int c1) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  int n = 0;
  for (int r = r0; r < r1; ++r) {
    for (int c = c0; c < c1; ++c) {
      const double x = a.image[r * a.width + c], y = b.image[r * b.width + c];
      sa += x, sb += y, saa += x * x, sbb += y * y, sab += x * y, ++n;
    }
  }
  const double cov = sab / n - sa / n * sb / n;
  return cov / std::sqrt((saa / n - sa / n * sa / n) * (sbb / n - sb / n * sb / n));
}

TEST_F(UltrasoundTest, SpeckleIsFixedInTissueAndStableUnderSlowMotion) {
  // Same pose twice: identical. 0.1 mm along the scan (elevation): nearly the same speckle;
  // 5 mm: decorrelated. Region: muscle between the vein and the bone (rows 75..105, 14 mm wide).
  const UltrasoundFrame base = at(0.3, 2.0);
  const Pose p0 = pose_;
  simulator_.simulate(p0, contact_, frame_);
  EXPECT_EQ(frame_.image, base.image);
  const auto shifted = [&](double along) {
    Pose p = p0;
    p.position += along * (p0.orientation * Eigen::Vector3d::UnitX());
    tissue_.compute(p.position, p.orientation.toRotationMatrix(), Vector6d::Zero(), contact_);
    simulator_.simulate(p, contact_, frame_);
    return frame_;
  };
  EXPECT_GT(correlation(base, shifted(0.0001), 75, 105, 100, 160), 0.8);
  EXPECT_LT(correlation(base, shifted(0.005), 75, 105, 100, 160), 0.2);
}

TEST_F(UltrasoundTest, ContactParamsAgreeWithTheWorldsProbe) {
  // Put the world's robot where placeProbeOnOraclePath puts the probe (the planner's IK),
  // step once, and compare the world's tissue contact with this model's at the same pose.
  MujocoWorld world(phantom_.spec());
  KdlModel model(kUrdfPath);
  const Pose target = placeProbeOnOraclePath(phantom_, tissue_, 0.5, 3.0, 0.0, contact_);
  IkParams params;
  params.position_tolerance = 1e-7;
  params.orientation_tolerance = 1e-6;
  const IkResult ik = solveInverseKinematics(model, target, toVector7d(kPandaReadyPose), pandaJointRange(), params);
  ASSERT_TRUE(ik.converged) << "IK: " << ik.position_error << " m, " << ik.orientation_error << " rad after " << ik.iterations;
  const Vector7d& q = ik.q;
  world.setConfiguration(q);
  Vector7d g;
  model.gravity(q, g);
  world.step(g);
  const Pose pose = world.probePose();
  TissueContactState ours;
  tissue_.compute(pose.position, pose.orientation.toRotationMatrix(), world.probeTwist(), ours);
  const TissueContactState& theirs = world.tissueContact();
  ASSERT_TRUE(theirs.in_contact);
  EXPECT_NEAR(theirs.normal_force, 3.0, 0.05);
  EXPECT_NEAR(ours.normal_force, theirs.normal_force, 1e-9);
  for (int i = 0; i < TissueContactState::kPoints; ++i) {
    EXPECT_NEAR(ours.point_indentation[i], theirs.point_indentation[i], 1e-12) << "face point " << i;
  }
}

// ------------------------------------------------------------------ the anatomy of issue 23

// The default arm with a second vein on the artery's far side (paired), a tributary merging into
// the target vein at t = 0.4, a partial thrombus in the paired vein and a patch without gel.
PhantomSpec anatomySpec() {
  PhantomSpec spec = loadPhantomSpec(kPhantomPath);
  spec.name = "anatomy";
  spec.artery.lateral_from_vein = 0.006;
  spec.artery.depth_from_vein = 0.003;
  PhantomVeinSpec paired = spec.vein;
  paired.id = "paired";
  paired.radius = 0.0025;
  paired.collapse_force = 1.5;
  for (double& u : paired.lateral) u += 0.012;
  spec.other_veins.push_back(paired);
  PhantomVeinSpec tributary = spec.vein;
  tributary.id = "tributary";
  tributary.radius = 0.002;
  tributary.collapse_force = 3.0;
  for (double& u : tributary.lateral) u -= 0.009;
  tributary.from = 0.4;
  tributary.merge_into = "vein";
  tributary.merge_length = 0.1;
  spec.other_veins.push_back(tributary);
  spec.thrombi = {PhantomThrombusSpec{0.55, 0.70, 0.8, 0.6, "paired"}};
  return spec;
}

class AnatomyTest : public ::testing::Test {
 protected:
  explicit AnatomyTest(PhantomSpec spec = anatomySpec())
      : phantom_(std::move(spec)), tissue_(phantom_, probeContactParams(phantom_)),
        simulator_(phantom_, tissue_, ultrasoundGeometry(phantom_.spec())) {}

  const UltrasoundFrame& at(double s, double force, double lateral = 0.0, double time = 0.0) {
    pose_ = placeProbeOnOraclePath(phantom_, tissue_, s, force, lateral, contact_);
    simulator_.simulate(pose_, contact_, frame_, time);
    return frame_;
  }
  int labelled(int label) const {
    return static_cast<int>(std::count(frame_.labels.begin(), frame_.labels.end(), label));
  }

  Phantom phantom_;
  TissueContact tissue_;
  UltrasoundSimulator simulator_;
  Pose pose_;
  TissueContactState contact_;
  UltrasoundFrame frame_;
};

TEST_F(AnatomyTest, EveryVeinIsImagedAndLabelledWhereItLies) {
  // s = 0.55: t = 0.542, past the tributary's merge (t ∈ [0.4, 0.5]), before the thrombus.
  const UltrasoundFrame& f = at(0.55, 3.0);
  ASSERT_EQ(f.veins.size(), 3u);
  int checked = 0;
  for (int k = 0; k < 3; ++k) {
    SCOPED_TRACE(::testing::Message() << "vein " << phantom_.veinSpec(k).id);
    ASSERT_TRUE(f.veins[k].visible);
    EXPECT_EQ(f.vein_pixels[k], labelled(k + 1));
    EXPECT_GT(f.vein_pixels[k], 50);
    if (f.veins[k].coupled < 0.99) continue;  // part of its section lies in uncoupled columns
    // The labelled pixels' centroid lies on the vessel's own (displaced) centre.
    double sr = 0.0, sc = 0.0;
    for (int i = 0; i < f.width * f.height; ++i) {
      if (f.labels[i] == k + 1) sr += i / f.width, sc += i % f.width;
    }
    const Eigen::Vector2d centroid(sr / f.vein_pixels[k], sc / f.vein_pixels[k]);
    EXPECT_LT((centroid - f.veins[k].center_px).norm(), 1.5);
    ++checked;
  }
  EXPECT_GE(checked, 2);
  // y_P (the image's columns) points to −n when x_P runs along the arm: the paired vein (+12 mm
  // along n) lies left of the artery (+6 mm), the target vein right of it, the tributary (−9 mm)
  // right of the target vein.
  EXPECT_LT(f.veins[1].center_px.y(), f.artery.center_px.y());
  EXPECT_LT(f.artery.center_px.y(), f.veins[0].center_px.y());
  EXPECT_GT(f.veins[2].center_px.y(), f.veins[0].center_px.y());
  EXPECT_EQ(f.mask_pixels, f.vein_pixels[0] + f.vein_pixels[1] + f.vein_pixels[2]);
  EXPECT_EQ(f.vein.center_px, f.veins[0].center_px);
}

TEST_F(AnatomyTest, ATributaryMergesIntoTheTargetVein) {
  // Before t = 0.4 the tributary does not exist; at its start it is the target vein's lumen;
  // a merge length later it runs on its own, 9 mm beside.
  EXPECT_FALSE(phantom_.veinExists(2, 0.3));
  EXPECT_TRUE(phantom_.veinExists(2, 0.45));
  EXPECT_LT((phantom_.veinCenter(2, 0.4) - phantom_.veinCenter(0, 0.4)).norm(), 1e-12);
  EXPECT_NEAR(phantom_.veinRadius(2, 0.4), phantom_.veinRadius(0, 0.4), 1e-12);
  EXPECT_NEAR(phantom_.veinLateral(2, 0.5) - phantom_.veinLateral(0, 0.5), -0.009, 1e-12);
  const double s_before = 0.25;
  EXPECT_FALSE(at(s_before, 1.0).veins[2].present);
  EXPECT_EQ(labelled(3), 0);
  // The tangent of the blended centre line is its derivative (finite differences).
  for (double t : {0.42, 0.45, 0.48}) {
    const Eigen::Vector3d fd = (phantom_.veinCenter(2, t + 1e-6) - phantom_.veinCenter(2, t - 1e-6)).normalized();
    EXPECT_LT((phantom_.veinTangent(2, t) - fd).norm(), 1e-5) << "t=" << t;
  }
}

TEST_F(AnatomyTest, EachVeinClosesByItsOwnCollapseForce) {
  // Centred on the target vein: each vein's collapse is f·w/F with its own F and pressure ratio.
  const UltrasoundFrame& f = at(0.3, 1.0);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(f.veins[k].collapse, 1.0 * f.veins[k].pressure_ratio / phantom_.collapseForce(k), 1e-9) << k;
  }
  EXPECT_LT(f.veins[1].pressure_ratio, f.veins[0].pressure_ratio);  // off-centre
  // The paired vein (1.5 N) closes before the target vein (4 N) under the same probe: at 3.8 N.
  const UltrasoundFrame& g = at(0.3, 3.8);
  EXPECT_GE(g.veins[1].collapse, 1.0 - 1e-12);
  EXPECT_EQ(g.vein_pixels[1], 0);
  EXPECT_NEAR(g.veins[0].collapse, 3.8 * g.veins[0].pressure_ratio / 4.0, 1e-9);
  EXPECT_LT(g.veins[0].collapse, 1.0);
  EXPECT_GT(g.vein_pixels[0], 0);
  // Its coapted walls are marked where it closed, around its centre.
  int walls = 0;
  const int row = static_cast<int>(std::lround(g.veins[1].center_px.x()));
  const int col = static_cast<int>(std::lround(g.veins[1].center_px.y()));
  for (int r = row - 4; r <= row + 4; ++r) {
    for (int c = col - 10; c <= col + 10; ++c) walls += g.collapsed_walls[r * g.width + c];
  }
  EXPECT_GT(walls, 20);
}

TEST_F(AnatomyTest, APartialThrombusLetsItsLumenShrinkByItsCompliance) {
  // The paired vein's thrombus (t ∈ [0.55, 0.70]): residual_open 0.8, compliance 0.6. Once its
  // free lumen has closed (f·w ≥ its 1.5 N), its section keeps what the clot fills:
  // 0.8·(1 − 0.6·min(1, f·w / (2 × 1.5 N))), down to (1 − 0.6)·0.8 = 0.32 when the clot yields.
  const double collapse_force = phantom_.collapseForce(1);
  std::vector<double> kept;
  for (double force : {4.5, 6.0, 14.0}) {
    const UltrasoundFrame& f = at(0.7, force);
    ASSERT_TRUE(f.veins[1].thrombosed);
    EXPECT_DOUBLE_EQ(f.veins[1].least_open, 0.4 * 0.8);
    EXPECT_FALSE(f.veins[0].thrombosed);
    const double load = force * f.veins[1].pressure_ratio;
    ASSERT_GE(load, collapse_force);
    const double clot = 0.8 * (1.0 - 0.6 * std::min(1.0, load / (2.0 * collapse_force)));
    kept.push_back(f.veins[1].area / f.veins[1].rest_area);
    EXPECT_NEAR(kept.back(), clot, 1e-9) << force << " N";
  }
  EXPECT_GT(kept.front(), kept.back() + 0.05);  // it resists by its compliance
  EXPECT_NEAR(kept.back(), 0.32, 1e-9);
  // A rigid clot (compliance 0) keeps residual_open.
  PhantomSpec rigid = anatomySpec();
  rigid.thrombi[0].compliance = 0.0;
  const Phantom rigid_phantom(rigid);
  const TissueContact rigid_tissue(rigid_phantom, probeContactParams(rigid_phantom));
  UltrasoundSimulator rigid_simulator(rigid_phantom, rigid_tissue);
  TissueContactState contact;
  const Pose pose = placeProbeOnOraclePath(rigid_phantom, rigid_tissue, 0.7, 14.0, 0.0, contact);
  UltrasoundFrame frame;
  rigid_simulator.simulate(pose, contact, frame);
  EXPECT_NEAR(frame.veins[1].area / frame.veins[1].rest_area, 0.8, 1e-9);
}

PhantomSpec dryPatchSpec() {
  PhantomSpec spec = loadPhantomSpec(kPhantomPath);
  // No gel over t ∈ [0.25, 0.40], 5–15 mm to the −n side of the ridge (beside the target vein,
  // which lies near the ridge there): the face must press the skin in by 3 mm to couple.
  spec.coupling_loss = {PhantomCouplingLossSpec{0.25, 0.40, {-0.015, -0.005}, 0.003}};
  return spec;
}

class CouplingTest : public AnatomyTest {
 protected:
  CouplingTest() : AnatomyTest(dryPatchSpec()) {}
};

TEST_F(CouplingTest, APatchWithoutGelShadowsItsColumnsUntilThePressureClosesTheGap) {
  const Phantom with_gel = Phantom::fromFile(kPhantomPath);
  const TissueContact tissue(with_gel, probeContactParams(with_gel));
  UltrasoundSimulator gel_simulator(with_gel, tissue);
  const auto compare = [&](double force, double* with_patch, double* without) {
    const UltrasoundFrame& f = at(0.3, force);
    *with_patch = f.coupled_fraction;
    UltrasoundFrame gel_frame;
    gel_simulator.simulate(pose_, contact_, gel_frame);
    *without = gel_frame.coupled_fraction;
  };
  double light = 0.0, light_gel = 0.0, hard = 0.0, hard_gel = 0.0;
  compare(1.0, &light, &light_gel);  // 0.9 mm of indentation: the patch is a shadow
  EXPECT_LT(light, light_gel - 0.1);
  // The shadow: its columns show only the face's reverberations, fading with depth.
  const UltrasoundFrame& f = at(0.3, 1.0);
  int first = -1;
  for (int c = f.width / 2; c < f.width && first < 0; ++c) {
    if (!f.column_coupled[c]) first = c;
  }
  ASSERT_GE(first, 0);
  const int shadow_col = (first + f.width - 1) / 2;  // amid the shadow: no coupled neighbour's echo
  ASSERT_FALSE(f.column_coupled[shadow_col]);
  int near_max = 0, deep_max = 0;
  for (int r = 0; r < 30; ++r) near_max = std::max<int>(near_max, f.image[r * f.width + shadow_col]);
  for (int r = 150; r < f.height; ++r) deep_max = std::max<int>(deep_max, f.image[r * f.width + shadow_col]);
  EXPECT_GT(near_max, 60);
  EXPECT_LT(deep_max, 10);
  EXPECT_GT(f.vein.coupled, 0.99);  // the vein beside the patch stays in view
  // Pressing harder squeezes the air out: 7 mm of indentation couples most of the patch.
  compare(10.0, &hard, &hard_gel);
  EXPECT_GT(hard, light + 0.3);
  EXPECT_GT(hard, hard_gel - 0.05);
}

TEST(UltrasoundPresets, TheDepthPresetSetsTheImageAndTheGainItsBrightness) {
  PhantomSpec deep = loadPhantomSpec(kPhantomPath);
  deep.ultrasound.depth = 0.07;
  const Phantom phantom(deep);
  const TissueContact tissue(phantom, probeContactParams(phantom));
  UltrasoundSimulator simulator(phantom, tissue, ultrasoundGeometry(phantom.spec()));
  EXPECT_DOUBLE_EQ(simulator.geometry().depth, 0.07);
  TissueContactState contact;
  const Pose pose = placeProbeOnOraclePath(phantom, tissue, 0.3, 2.0, 0.0, contact);
  UltrasoundFrame frame;
  simulator.simulate(pose, contact, frame);
  // The same vein 0.07/0.055 times higher in the image: its centre row scales by 0.055/0.07.
  const Phantom standard = Phantom::fromFile(kPhantomPath);
  UltrasoundSimulator standard_simulator(standard, tissue);
  UltrasoundFrame standard_frame;
  standard_simulator.simulate(pose, contact, standard_frame);
  EXPECT_NEAR(frame.vein.center_px.x(), standard_frame.vein.center_px.x() * 0.055 / 0.07, 0.05);
  // +6 dB of gain: brighter everywhere the image has echo.
  PhantomSpec bright = loadPhantomSpec(kPhantomPath);
  bright.ultrasound.gain_db = 6.0;
  const Phantom bright_phantom(bright);
  UltrasoundSimulator bright_simulator(bright_phantom, tissue);
  UltrasoundFrame bright_frame;
  bright_simulator.simulate(pose, contact, bright_frame);
  double sum = 0.0, bright_sum = 0.0;
  for (std::size_t i = 0; i < standard_frame.image.size(); ++i) {
    sum += standard_frame.image[i];
    bright_sum += bright_frame.image[i];
  }
  EXPECT_GT(bright_sum, 1.1 * sum);
}

TEST(UltrasoundSimulatorTest, RejectsBadGeometryAndParametersNamingTheField) {
  const Phantom phantom(PhantomSpec{});
  const TissueContact tissue(phantom, probeContactParams(phantom));
  UltrasoundGeometry geometry;
  geometry.depth = -0.01;
  try {
    UltrasoundSimulator simulator(phantom, tissue, geometry);
    FAIL() << "negative depth accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("geometry.depth"), std::string::npos) << error.what();
  }
  UltrasoundParams params;
  params.speckle = 1.5;
  try {
    UltrasoundSimulator simulator(phantom, tissue, UltrasoundGeometry{}, params);
    FAIL() << "speckle 1.5 accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("speckle"), std::string::npos) << error.what();
  }
  TissueContactState contact;
  EXPECT_THROW(placeProbeOnOraclePath(phantom, tissue, 1.2, 1.0, 0.0, contact), std::invalid_argument);
  EXPECT_THROW(placeProbeOnOraclePath(phantom, tissue, 0.5, -1.0, 0.0, contact), std::invalid_argument);
}

}  // namespace
}  // namespace robdvt
