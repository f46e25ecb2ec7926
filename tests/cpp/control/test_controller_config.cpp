// config/controller.yaml's virtual_fixture section: its defaults are the shipped file's, and a bad
// value or unknown field is an error naming the file and the field.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "robdvt/core/yaml_fields.h"
#include "robdvt/loop/controller_config.h"

namespace robdvt {
namespace {

// The error loading a config whose only content is `yaml`, or "" if it loads. The file is this
// test process's own: ctest -j runs each test of this file as a process at the same time.
std::string loadError(const std::string& yaml) {
  const std::string path =
      ::testing::TempDir() + "controller_config_test_" + std::to_string(::getpid()) + ".yaml";
  std::ofstream(path) << yaml;
  try {
    loadControllerConfig(path);
  } catch (const ConfigError& error) {
    std::remove(path.c_str());
    return error.what();
  }
  std::remove(path.c_str());
  return "";
}

TEST(ControllerConfig, TheLandingLawIsSelectedByNameAndTheShippedOneIsTheDefault) {
  EXPECT_EQ(loadControllerConfig("config/controller.yaml").landing_law,
            defaultControllerConfig().landing_law);
  EXPECT_EQ(defaultControllerConfig().landing_law, LandingLaw::kSpringLead);
  EXPECT_EQ(loadError("contact: {landing_law: paper}"), "");
  EXPECT_EQ(loadError("contact: {landing_law: spring_lead}"), "");
  const std::string bad = loadError("contact: {landing_law: eq5}");
  EXPECT_NE(bad.find("contact.landing_law"), std::string::npos) << bad;
  EXPECT_NE(bad.find("paper or spring_lead"), std::string::npos) << bad;
}

TEST(ControllerConfig, TheTrackingLawIsSelectedByNameAndTheShippedOneIsTheDefault) {
  const ControllerConfig shipped = loadControllerConfig("config/controller.yaml");
  EXPECT_EQ(shipped.tracking_law, defaultControllerConfig().tracking_law);
  // The default is the law bench vf found safe on every phantom (docs/results.md): with
  // feed_forward the tissue force swung ±5 N about f_d on random phantom 418541524.
  EXPECT_EQ(defaultControllerConfig().tracking_law, TrackingLaw::kPaper);
  EXPECT_EQ(shipped.stiffness_estimate.prior, defaultControllerConfig().stiffness_estimate.prior);
  EXPECT_EQ(shipped.stiffness_estimate.memory_depth,
            defaultControllerConfig().stiffness_estimate.memory_depth);
  EXPECT_EQ(shipped.stiffness_estimate.f_low, shipped.contact_filter.f_low);
  EXPECT_EQ(loadError("contact: {tracking_law: paper}"), "");
  EXPECT_EQ(loadError("contact: {tracking_law: feed_forward}"), "");
  const std::string bad = loadError("contact: {tracking_law: ff}");
  EXPECT_NE(bad.find("contact.tracking_law"), std::string::npos) << bad;
  EXPECT_NE(bad.find("paper or feed_forward"), std::string::npos) << bad;
  const std::string soft = loadError("contact: {tissue_stiffness_prior: 10}");
  EXPECT_NE(soft.find("contact.tissue_stiffness_prior"), std::string::npos) << soft;
}

TEST(ControllerConfig, TheShippedVirtualFixtureIsTheDefaultsAndTheAuthorsValues) {
  const InteractParams shipped = loadControllerConfig("config/controller.yaml").interact;
  const InteractParams defaults = defaultControllerConfig().interact;
  const VirtualFixtureParams& f = shipped.fixture;
  EXPECT_EQ(f.path_dead_zone, defaults.fixture.path_dead_zone);
  EXPECT_EQ(f.path_dead_zone, 1.0);   // the authors' d_x
  EXPECT_EQ(f.path_force_limit, 4.5);
  EXPECT_EQ(f.path_gain, 0.07);
  EXPECT_EQ(f.force_dead_zone, 1.5);  // the authors' d_z
  EXPECT_EQ(f.force_force_limit, 4.0);
  EXPECT_EQ(f.f_min, 2.0);
  EXPECT_EQ(f.f_max, defaults.fixture.f_max);
  EXPECT_EQ(f.max_path_speed, defaults.fixture.max_path_speed);
  EXPECT_EQ(f.force_gain, defaults.fixture.force_gain);
  EXPECT_EQ(f.interaction_bandwidth, defaults.fixture.interaction_bandwidth);
  EXPECT_EQ(f.detent_width, defaults.fixture.detent_width);
  EXPECT_EQ(f.detent_speed, defaults.fixture.detent_speed);
  EXPECT_EQ(f.detent_time, defaults.fixture.detent_time);
  EXPECT_LE(f.detent_speed, f.max_path_speed);
  EXPECT_EQ(shipped.gains.stiffness, defaults.gains.stiffness);
  EXPECT_EQ(shipped.gains.damping, defaults.gains.damping);
  EXPECT_EQ(shipped.stiffness_ramp, defaults.stiffness_ramp);
  EXPECT_EQ(shipped.pedal_timeout, defaults.pedal_timeout);
}

TEST(ControllerConfig, ABadVirtualFixtureFieldNamesTheFileAndTheField) {
  EXPECT_EQ(loadError("virtual_fixture: {path_gain: 0.05}"), "");
  const std::string unknown = loadError("virtual_fixture: {dead_zone: 1.0}");
  EXPECT_NE(unknown.find("controller_config_test_"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("virtual_fixture.dead_zone"), std::string::npos) << unknown;
  EXPECT_NE(loadError("virtual_fixture: {f_max: 15.0}").find("virtual_fixture.f_max"), std::string::npos);
  EXPECT_NE(loadError("virtual_fixture: {f_min: 1.5}").find("virtual_fixture.f_min"),
            std::string::npos);  // below contact_filter.f_high (2 N): the force would limit-cycle
  EXPECT_NE(loadError("virtual_fixture: {max_path_speed: 0.05}").find("virtual_fixture.max_path_speed"),
            std::string::npos);  // above the 30 mm/s scan speed limit
  EXPECT_NE(loadError("virtual_fixture: {force_gain: 3.0}").find("virtual_fixture.force_gain"),
            std::string::npos);  // 3 · 2.5 = 7.5 N/s, faster than the 5 N/s f_d ramp
  EXPECT_NE(loadError("virtual_fixture: {path_dead_zone: 5.0}").find("virtual_fixture.path_force_limit"),
            std::string::npos);
  EXPECT_NE(loadError("virtual_fixture: {stiffness: [1, 2, 3]}").find("virtual_fixture.stiffness"),
            std::string::npos);
}

// Issue 20.16: a workspace reaching a metre under the table and a contact spring of 1.2e-3 N/m
// passed validation.
TEST(ControllerConfig, TheWorkspaceAndTheProbeSpringsHavePlausibleRanges) {
  const std::string below = loadError("safety: {workspace_min: [0.30, -0.25, -1.0]}");
  EXPECT_NE(below.find("field 'safety.workspace_min': z = -1 m is outside [-0.05, 1.2] m"), std::string::npos)
      << below;
  const std::string far = loadError("safety: {workspace_max: [1.5, 0.25, 0.30]}");
  EXPECT_NE(far.find("field 'safety.workspace_max': x = 1.5 m is outside [-0.9, 0.9] m"), std::string::npos) << far;
  const std::string weak = loadError("contact: {stiffness: [0.0012, 1200, 1200, 90, 90, 90]}");
  EXPECT_NE(weak.find("field 'contact.stiffness': item 0 is 0.0012 N/m: a probe held by a spring under 100 N/m"),
            std::string::npos)
      << weak;
  const std::string limp = loadError("move: {stiffness: [1200, 1200, 1200, 90, 90, 0]}");
  EXPECT_NE(limp.find("field 'move.stiffness': item 5 is 0 N·m/rad"), std::string::npos) << limp;
  EXPECT_NE(loadError("virtual_fixture: {stiffness: [15000, 15000, 50, 150, 150, 150]}")
                .find("field 'virtual_fixture.stiffness': item 2 is 50 N/m"),
            std::string::npos);
  EXPECT_EQ(loadError("safety: {workspace_min: [0.30, -0.25, -0.04]}"), "");
}

}  // namespace
}  // namespace robdvt
