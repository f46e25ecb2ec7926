// PathModel: golden evaluations (shared with pytest), exact endpoints, analytic s-derivatives
// against finite differences, clamping, closest-point queries against brute force, validation
// reasons, JSON and LCM round trips, and no heap allocation in evaluation or copies.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "robdvt/path/path_model.h"
#include "robdvt/path/path_model_json.h"
#include "robdvt/path/path_model_validation.h"

#include "allocation_counter.h"

namespace robdvt {
namespace {

const char* kGoldenModel = "tests/data/golden_path_model.json";
const char* kGoldenExpected = "tests/data/golden_path_model_expected.json";
constexpr double kGoldenTolerance = 1e-12;

PathModelData golden() { return loadPathModelJson(kGoldenModel); }

template <int N>
Eigen::Matrix<double, N, 1> row(const YAML::Node& table, std::size_t k) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = table[k][i].as<double>();
  return v;
}

Eigen::Vector4d wxyz(const Eigen::Quaterniond& q) { return Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()); }

// True if a kernel's truncation edge (where ψ steps) lies within [s − h, s + h].
bool nearTruncation(const PathModelData& data, double s, double h) {
  for (const PathKernelLayout* layout : {&data.position_kernels, &data.orientation_kernels}) {
    const double spacing = 1.0 / (layout->count - 1);
    const double radius = layout->theta / std::sqrt(layout->h / (spacing * spacing));
    for (int i = 0; i < layout->count; ++i) {
      for (const double edge : {i * spacing - radius, i * spacing + radius}) {
        if (std::abs(edge - s) <= h) return true;
      }
    }
  }
  return false;
}

TEST(PathModel, ReproducesGoldenEvaluations) {
  const PathModel model(golden());
  const YAML::Node expected = YAML::LoadFile(kGoldenExpected);
  const YAML::Node s = expected["s"];
  ASSERT_GT(s.size(), 100u);
  double worst = 0.0;
  for (std::size_t k = 0; k < s.size(); ++k) {
    const PathSample p = model.sample(s[k].as<double>());
    worst = std::max(worst, (p.position - row<3>(expected["position"], k)).cwiseAbs().maxCoeff());
    worst = std::max(worst, (p.position_ds - row<3>(expected["position_ds"], k)).cwiseAbs().maxCoeff());
    worst = std::max(worst, (wxyz(p.orientation) - row<4>(expected["orientation"], k)).cwiseAbs().maxCoeff());
    worst = std::max(worst, (p.orientation_ds - row<4>(expected["orientation_ds"], k)).cwiseAbs().maxCoeff());
    worst = std::max(worst, (p.angular_rate_ds - row<3>(expected["angular_rate_ds"], k)).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst, kGoldenTolerance);
}

TEST(PathModel, EndpointsAreExact) {
  const PathModelData data = golden();
  const PathModel model(data);
  EXPECT_EQ(model.position(0.0), data.x0);
  EXPECT_EQ(model.position(1.0), data.xg);
  // e_Qg = 0 for a fitted model, so F_Q(1) = Q_g exactly.
  ASSERT_EQ(data.eqg, Eigen::Vector3d::Zero());
  EXPECT_EQ(wxyz(model.orientation(1.0)), data.qg);
}

TEST(PathModel, DerivativesMatchFiniteDifferences) {
  const PathModelData data = golden();
  const PathModel model(data);
  const double h = 1e-6;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uniform(h, 1.0 - h);
  int checked = 0;
  while (checked < 200) {
    const double s = uniform(rng);
    if (nearTruncation(data, s, 2 * h)) continue;  // ψ steps there: no derivative to compare with
    const PathSample p = model.sample(s);
    const PathSample lo = model.sample(s - h);
    const PathSample hi = model.sample(s + h);
    const Eigen::Vector3d dp = (hi.position - lo.position) / (2 * h);
    const Eigen::Vector4d dq = (wxyz(hi.orientation) - wxyz(lo.orientation)) / (2 * h);
    // Central differences err by f'''·h²/6: ~1e-10 here; allow 1e-7 relative to the magnitudes.
    EXPECT_LE((p.position_ds - dp).norm(), 1e-7 * std::max(1.0, dp.norm())) << "s = " << s;
    EXPECT_LE((p.orientation_ds - dq).norm(), 1e-7 * std::max(1.0, dq.norm())) << "s = " << s;
    const Eigen::Quaterniond dq_quat(dq[0], dq[1], dq[2], dq[3]);
    const Eigen::Vector3d omega = 2.0 * (dq_quat * p.orientation.conjugate()).vec();
    EXPECT_LE((p.angular_rate_ds - omega).norm(), 1e-7 * std::max(1.0, omega.norm())) << "s = " << s;
    ++checked;
  }
}

TEST(PathModel, OrientationIsUnitAndTangentToItsDerivative) {
  const PathModel model(golden());
  for (int k = 0; k <= 1000; ++k) {
    const PathSample p = model.sample(k / 1000.0);
    EXPECT_NEAR(p.orientation.norm(), 1.0, 1e-12);
    // d/ds |q|² = 2 q·q' = 0 for a unit quaternion.
    EXPECT_NEAR(wxyz(p.orientation).dot(p.orientation_ds), 0.0, 1e-12);
  }
}

TEST(PathModel, ClampsSAndPropagatesNonFinite) {
  const PathModel model(golden());
  EXPECT_EQ(model.position(-0.5), model.position(0.0));
  EXPECT_EQ(model.position(1.5), model.position(1.0));
  EXPECT_EQ(model.sample(2.0).s, 1.0);
  const PathSample bad = model.sample(std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(std::isnan(bad.position.x()));
  EXPECT_TRUE(std::isnan(bad.orientation.w()));
  EXPECT_TRUE(std::isnan(model.position(std::numeric_limits<double>::infinity()).x()));
  EXPECT_TRUE(std::isnan(model.closestPoint(Eigen::Vector3d::Constant(std::nan(""))).s));
}

TEST(PathModel, EmptyModelIsAConstantPose) {
  const PathModel model;
  EXPECT_TRUE(model.empty());
  const PathSample p = model.sample(0.5);
  EXPECT_EQ(p.position, Eigen::Vector3d::Zero());
  EXPECT_EQ(p.position_ds, Eigen::Vector3d::Zero());
  EXPECT_EQ(wxyz(p.orientation), Eigen::Vector4d(1, 0, 0, 0));
  EXPECT_FALSE(PathModel(golden()).empty());
}

// Brute-force closest s: dense sampling, then golden-section refinement of the best interval.
double bruteForceClosest(const PathModel& model, const Eigen::Vector3d& point) {
  const int n = 20001;
  int best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n; ++k) {
    const double d = (model.position(static_cast<double>(k) / (n - 1)) - point).norm();
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  }
  double a = std::max(0, best - 1) / double(n - 1);
  double b = std::min(n - 1, best + 1) / double(n - 1);
  const double ratio = (std::sqrt(5.0) - 1.0) / 2.0;
  for (int it = 0; it < 80; ++it) {
    const double c = b - ratio * (b - a);
    const double d = a + ratio * (b - a);
    if ((model.position(c) - point).norm() < (model.position(d) - point).norm()) {
      b = d;
    } else {
      a = c;
    }
  }
  return 0.5 * (a + b);
}

// Largest step of F_p at a kernel truncation edge, m.
double largestTruncationStep(const PathModel& model, const PathModelData& data) {
  double step = 0.0;
  for (const PathKernelLayout* layout : {&data.position_kernels}) {
    const double spacing = 1.0 / (layout->count - 1);
    const double radius = layout->theta / std::sqrt(layout->h / (spacing * spacing));
    for (int i = 0; i < layout->count; ++i) {
      for (const double edge : {i * spacing - radius, i * spacing + radius}) {
        if (edge <= 0.0 || edge >= 1.0) continue;
        step = std::max(step, (model.position(edge + 1e-13) - model.position(edge - 1e-13)).norm());
      }
    }
  }
  return step;
}

void expectClosestMatchesBruteForce(const PathModelData& data, double distance_tolerance, double s_tolerance) {
  const PathModel model(data);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> offset(0.0, 0.004);  // within a few mm of the path
  for (int trial = 0; trial < 100; ++trial) {
    const double s_true = uniform(rng);
    const Eigen::Vector3d point = model.position(s_true) + Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
    const double s_ref = bruteForceClosest(model, point);
    const double d_ref = (model.position(s_ref) - point).norm();
    const PathClosestPoint global = model.closestPoint(point);
    const PathClosestPoint local = model.closestPoint(point, s_true + 0.01, 0.05);
    for (const PathClosestPoint& found : {global, local}) {
      EXPECT_NEAR(found.distance, d_ref, distance_tolerance) << "trial " << trial;
      EXPECT_NEAR(found.s * data.path_length, s_ref * data.path_length, s_tolerance) << "trial " << trial;
    }
    EXPECT_LE(global.evaluations, PathModel::kGlobalSamples + PathModel::kMaxRefineIterations + 2);
    EXPECT_LE(local.evaluations, PathModel::kLocalSamples + PathModel::kMaxRefineIterations + 2);
  }
}

TEST(PathModel, ClosestPointMatchesBruteForce) {
  // With θ = 8 the truncation steps (e^{-θ²/2} ≈ 1e-14 of a kernel) vanish and the closest point
  // is well defined: same distance to 1 nm, same s to 1 µm along the path.
  PathModelData smooth = golden();
  smooth.position_kernels.theta = 8.0;
  smooth.orientation_kernels.theta = 8.0;
  expectClosestMatchesBruteForce(smooth, 1e-9, 1e-6);
}

// A converged Newton step that lands on the bracket's end was replaced by a bisection, so queries
// on a straight path stopped up to 1 µm along it from the foot point after all 16 iterations.
TEST(PathModel, ClosestPointOnAStraightPathIsExact) {
  PathModelData data = golden();
  std::fill(data.weights_position.begin(), data.weights_position.end(), 0.0);
  data.xg = data.x0 + Eigen::Vector3d(0.08, 0.30, 0.03);
  data.path_length = (data.xg - data.x0).norm();
  const PathModel model(data);
  const Eigen::Vector3d across = (data.xg - data.x0).cross(Eigen::Vector3d::UnitZ()).normalized();
  for (int k = 1; k < 200; ++k) {
    const double s = k / 200.0 + 1e-4 * std::sin(k);
    const PathClosestPoint found = model.closestPoint(model.position(s) + 0.002 * across);
    EXPECT_NEAR(found.s, s, 1e-12) << k;
    EXPECT_LT(found.evaluations, PathModel::kGlobalSamples + 5) << k;
  }
}

TEST(PathModel, ClosestPointWithTruncatedKernelsIsWithinTheSteps) {
  // With the paper's θ = 3.5, F_p steps by micrometres at the truncation edges, which can move the
  // minimiser along a flat distance valley by ~0.1 mm; the distance is still right to the step.
  const PathModelData data = golden();
  const double step = largestTruncationStep(PathModel(data), data);
  EXPECT_GT(step, 0.0);
  EXPECT_LT(step, 1e-5);
  expectClosestMatchesBruteForce(data, step + 1e-9, 0.5e-3);
}

TEST(PathModel, ClosestPointBeyondTheEndsIsTheEnd) {
  const PathModelData data = golden();
  const PathModel model(data);
  const Eigen::Vector3d before = data.x0 - 0.05 * model.sample(0.0).position_ds.normalized();
  const Eigen::Vector3d after = data.xg + 0.05 * model.sample(1.0).position_ds.normalized();
  EXPECT_EQ(model.closestPoint(before).s, 0.0);
  EXPECT_EQ(model.closestPoint(after).s, 1.0);
  EXPECT_EQ(model.closestPoint(after, 0.98, 0.05).s, 1.0);
  // A window that excludes the true closest point returns the window's best.
  const PathClosestPoint windowed = model.closestPoint(after, 0.5, 0.1);
  EXPECT_NEAR(windowed.s, 0.6, 1e-9);
}

TEST(PathModel, EvaluationAndCopyDoNotAllocate) {
  const PathModel model(golden());
  PathModel copy;
  double sink = 0.0;
  ASSERT_TRUE(allocationCounterWorks());
  EXPECT_EQ(allocationsDuring([&] {
              for (int k = 0; k <= 1000; ++k) {
                const PathSample p = model.sample(k / 1000.0);
                sink += p.position.x() + p.orientation.w();
                sink += model.closestPoint(p.position + Eigen::Vector3d(0.001, 0.0, 0.0), k / 1000.0, 0.05).s;
              }
              sink += model.closestPoint(Eigen::Vector3d(0.5, 0.0, 0.1)).s;
              copy = model;
              const PathModel another(copy);
              sink += another.position(0.3).x();
            }),
            0);
  EXPECT_TRUE(std::isfinite(sink));
}

TEST(PathModel, DataRoundTripsThroughTheModel) {
  const PathModelData data = golden();
  const PathModelData back = PathModel(data).data();
  EXPECT_EQ(back.weights_position, data.weights_position);
  EXPECT_EQ(back.weights_orientation, data.weights_orientation);
  EXPECT_EQ(back.source, data.source);
  EXPECT_EQ(back.id, data.id);
  EXPECT_EQ(pathModelDataToJson(back), pathModelDataToJson(data));
}

// ------------------------------------------------------------------------------- validation
std::string rejection(const PathModelData& data) {
  const auto reason = validatePathModel(data, WorkspaceBox());
  return reason ? *reason : std::string();
}

TEST(PathModelValidation, AcceptsTheGoldenModel) { EXPECT_EQ(rejection(golden()), ""); }

TEST(PathModelValidation, RejectsNonFiniteWeights) {
  PathModelData data = golden();
  data.weights_position[41 + 7] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(rejection(data), "field 'weights_position': element [1][7] is not a finite number");
  EXPECT_THROW(PathModel{data}, std::invalid_argument);
  data = golden();
  data.weights_orientation[3] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(rejection(data), "field 'weights_orientation': element [0][3] is not a finite number");
  data = golden();
  data.x0[2] = std::nan("");
  EXPECT_EQ(rejection(data), "field 'x0': element 2 is not a finite number");
}

TEST(PathModelValidation, RejectsCountsThatDisagreeWithTheArrays) {
  PathModelData data = golden();
  data.weights_position.pop_back();
  EXPECT_EQ(rejection(data), "field 'weights_position': expected 3×41 numbers, got 122");
  data = golden();
  data.orientation_kernels.count = 80;
  EXPECT_EQ(rejection(data), "field 'weights_orientation': expected 3×80 numbers, got 243");
  data = golden();
  data.position_kernels.count = 1;
  EXPECT_EQ(rejection(data), "field 'position_kernels.count': 1 is outside [2, 256]");
  data.position_kernels.count = 300;
  EXPECT_EQ(rejection(data), "field 'position_kernels.count': 300 is outside [2, 256]");
}

// Issue 20.15: a model with one orientation weight 1e308 passed and evaluated to NaN quaternions.
TEST(PathModelValidation, RejectsAbsurdMagnitudesNamingTheField) {
  PathModelData data = golden();
  data.weights_orientation[5] = 1e308;
  EXPECT_EQ(rejection(data), "field 'weights_orientation': element [0][5] is 1e+308, beyond ±100");
  data = golden();
  data.weights_position[3 * 41 - 1] = -11.0;
  EXPECT_EQ(rejection(data), "field 'weights_position': element [2][40] is -11, beyond ±10");
  data = golden();
  data.xg.y() = 1e9;
  EXPECT_EQ(rejection(data), "field 'xg': element 1 is 1e+09, beyond ±10");
  data = golden();
  data.eq0.z() = 200.0;
  EXPECT_EQ(rejection(data), "field 'eq0': element 2 is 200, beyond ±100");
  // Within the bounds the model evaluates to unit quaternions everywhere.
  data = golden();
  for (double& w : data.weights_orientation) w = 100.0;
  const PathModel model(data);
  for (int k = 0; k <= 100; ++k) {
    const Eigen::Quaterniond q = model.orientation(k / 100.0);
    ASSERT_TRUE(q.coeffs().allFinite());
    EXPECT_NEAR(q.norm(), 1.0, 1e-12);
  }
}

TEST(PathModelValidation, RejectsBadKernelAndModulationParameters) {
  PathModelData data = golden();
  data.position_kernels.theta = 0.5;  // θ/√h = 0.29: gaps between the kernels
  EXPECT_NE(rejection(data).find("field 'position_kernels.theta'"), std::string::npos) << rejection(data);
  data = golden();
  data.orientation_kernels.h = -1.0;
  EXPECT_NE(rejection(data).find("field 'orientation_kernels.h'"), std::string::npos) << rejection(data);
  data = golden();
  data.modulation_a = 0.0;
  EXPECT_NE(rejection(data).find("field 'modulation_a'"), std::string::npos) << rejection(data);
  data = golden();
  data.qg *= 0.5;
  EXPECT_NE(rejection(data).find("field 'qg': not a unit quaternion"), std::string::npos) << rejection(data);
  data = golden();
  data.source = std::string(40, 'x');
  EXPECT_NE(rejection(data).find("field 'source'"), std::string::npos) << rejection(data);
}

TEST(PathModelValidation, RejectsPathLengthOutOfBoundsOrInconsistent) {
  PathModelData data = golden();
  data.path_length = 0.001;
  EXPECT_NE(rejection(data).find("field 'path_length': 0.001 m is outside"), std::string::npos) << rejection(data);
  data.path_length = 5.0;
  EXPECT_NE(rejection(data).find("field 'path_length'"), std::string::npos) << rejection(data);
  data.path_length = 0.2;  // the curve is 0.307 m long: the parameterisation would run 1.5× fast
  EXPECT_NE(rejection(data).find("not parameterised by arc length"), std::string::npos) << rejection(data);
  data.path_length = 0.45;
  EXPECT_NE(rejection(data).find("but the path is 0.3075 m long"), std::string::npos) << rejection(data);
}

TEST(PathModelValidation, RejectsAPathOutsideTheWorkspace) {
  PathModelData data = golden();
  data.x0.z() += 0.5;  // the start rises above the box
  const std::string reason = rejection(data);
  EXPECT_EQ(reason.rfind("path: leaves the workspace box at s = 0.0000", 0), 0u) << reason;
  WorkspaceBox small;
  small.max.y() = 0.0;
  const auto narrow = validatePathModel(golden(), small);
  ASSERT_TRUE(narrow);
  EXPECT_NE(narrow->find("leaves the workspace box"), std::string::npos);
}

// ------------------------------------------------------------------------------------- JSON
TEST(PathModelJson, RoundTripsBitForBit) {
  const PathModelData data = golden();
  const PathModelData back = pathModelDataFromJson(pathModelDataToJson(data));
  EXPECT_EQ(back.weights_position, data.weights_position);
  EXPECT_EQ(back.weights_orientation, data.weights_orientation);
  EXPECT_EQ(back.x0, data.x0);
  EXPECT_EQ(back.qg, data.qg);
  EXPECT_EQ(back.path_length, data.path_length);
}

std::string jsonError(const std::string& text) {
  try {
    pathModelDataFromJson(text);
  } catch (const std::runtime_error& error) {
    return error.what();
  }
  return "";
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(PathModelJson, NamesTheBadField) {
  const std::string text = pathModelDataToJson(golden());
  EXPECT_EQ(jsonError(replaced(text, "\"x0\"", "\"x_0\"")),
            "field 'x_0': unknown field (known: format, version, id, source, path_length, modulation_a, "
            "position_kernels, orientation_kernels, weights_position, weights_orientation, x0, xg, eq0, eqg, qg)");
  EXPECT_EQ(jsonError(replaced(text, "  \"x0\": [", "  \"x0\": 0, \"unused\": [")).rfind("field 'unused'", 0), 0u);
  EXPECT_EQ(jsonError(replaced(text, "\"format\": \"robdvt.path_model\"", "\"format\": \"other\"")),
            "field 'format': expected \"robdvt.path_model\"");
  EXPECT_EQ(jsonError(replaced(text, "\"count\": 41", "\"count\": 40")),
            "field 'weights_position': expected 3×40 numbers, got 41 in row 0");
  EXPECT_EQ(jsonError("[1, 2]"), "not a JSON object");
  EXPECT_EQ(jsonError("{\"format\": "), "not valid JSON: line 1, column 12: unexpected end of text, expected a value");
  EXPECT_THROW(loadPathModelJson("tests/data/no_such_model.json"), std::runtime_error);
}

TEST(PathModelJson, RejectsRepeatedKeysAndQuotedNumbers) {
  const std::string text = pathModelDataToJson(golden());
  // A second "path_length" would otherwise be ignored without a word (yaml-cpp keeps the first).
  EXPECT_EQ(jsonError(replaced(text, "\"path_length\": ", "\"path_length\": 0.5, \"path_length\": ")),
            "field 'path_length': given twice (a JSON object takes each key once)");
  EXPECT_EQ(jsonError(replaced(text, "\"count\": 41", "\"count\": 41, \"count\": 41")),
            "field 'position_kernels.count': given twice (a JSON object takes each key once)");
  EXPECT_EQ(jsonError(replaced(text, "\"id\": 7", "\"id\": \"7\"")),
            "field 'id': expected an integer, got the string \"7\"");
}

// Issue 20.15: the reader was yaml-cpp, so YAML forms, trailing text and unknown keys passed.
TEST(PathModelJson, IsStrictJson) {
  const std::string text = pathModelDataToJson(golden());
  const auto error_with = [&](const std::string& from, const std::string& to) { return jsonError(replaced(text, from, to)); };
  const std::string path_length = "\"path_length\": 0.30748625147625813";
  const auto value_error = [&](const std::string& value) { return error_with(path_length, "\"path_length\": " + value); };
  for (const char* token : {".inf", "~", "'3.0'", "0x10", "NaN", "Infinity", "+1", ".5", "01", "1.", "1e"}) {
    EXPECT_NE(value_error(token).find("not valid JSON: line 6"), std::string::npos) << token << ": " << value_error(token);
  }
  EXPECT_EQ(value_error("null"), "field 'path_length': expected a number, got null");
  EXPECT_EQ(value_error("\"0.3\""), "field 'path_length': expected a number, got the string \"0.3\"");
  EXPECT_EQ(value_error("1e400"), "field 'path_length': expected a finite number, got 1e400");
  EXPECT_EQ(value_error("[0.3]"), "field 'path_length': expected a number, got a list");
  EXPECT_EQ(error_with("\"count\": 41", "\"count\": 41.0"), "field 'position_kernels.count': expected an integer, got 41.0");
  EXPECT_EQ(error_with("\"version\": 1", "\"version\": true"), "field 'version': expected an integer, got a boolean");
  EXPECT_EQ(error_with("\"id\": 7", "\"id\": 7, \"colour\": \"red\""),
            "field 'colour': unknown field (known: format, version, id, source, path_length, modulation_a, "
            "position_kernels, orientation_kernels, weights_position, weights_orientation, x0, xg, eq0, eqg, qg)");
  EXPECT_EQ(error_with("\"count\": 41", "\"count\": 41, \"spacing\": 2"),
            "field 'position_kernels.spacing': unknown field (known: count, h, theta)");
  EXPECT_NE(jsonError(text + "garbage").find("unexpected text after the JSON object"), std::string::npos);
  EXPECT_NE(jsonError(text + "{}").find("unexpected text after the JSON object"), std::string::npos);
  EXPECT_EQ(jsonError(text + " \n\t"), "");  // trailing white space is JSON
  EXPECT_NE(jsonError("// comment\n" + text).find("not valid JSON: line 1, column 1"), std::string::npos);
  EXPECT_NE(jsonError(std::string(100, '[')).find("nested deeper than"), std::string::npos);
  EXPECT_NE(jsonError("{\"format\": \"robdvt.path_model").find("unterminated string"), std::string::npos);
  // Escapes are decoded (the source tag is free text).
  const PathModelData escaped = pathModelDataFromJson(replaced(text, "\"source\": \"golden\"", "\"source\": \"g\\u00e9\\n\""));
  EXPECT_EQ(escaped.source, "g\xc3\xa9\n");
}

// Random and mutated model files through the C++ loader: each one is refused with a
// std::runtime_error or read; a read one that passes the structure check evaluates to finite unit
// poses everywhere. Counts are printed for the closing note.
TEST(PathModelJson, FuzzedFilesAreRefusedOrEvaluateFinite) {
  const std::string base = pathModelDataToJson(golden());
  const std::vector<std::string> tokens = {".inf", "~", "null", "'3.0'", "0x10", "NaN", "1e308", "-1e308",
                                           "1e400", "[]", "{}", "[[", "\"", ",", ":", "true", "-0",
                                           "\\u0000", "\\ud800", "\"x\": 1", "01", "3.", "+1", "\n"};
  std::mt19937 rng(2015);
  const auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  int refused = 0, read = 0, structured = 0;
  constexpr int kFiles = 20000;
  for (int k = 0; k < kFiles; ++k) {
    std::string text = base;
    const int edits = 1 + static_cast<int>(pick(3));
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = pick(text.size() + 1);
      const std::size_t span = 1 + pick(12);
      switch (pick(6)) {
        case 0: if (at < text.size()) text[at] = static_cast<char>(pick(256)); break;
        case 1: text.erase(at, span); break;
        case 2: text.insert(at, text.substr(at, span)); break;
        case 3: text.insert(at, tokens[pick(tokens.size())]); break;
        case 4: text.resize(at); break;
        default: {
          std::string noise(pick(64), '\0');
          for (char& c : noise) c = static_cast<char>(pick(256));
          text.insert(at, noise);
        }
      }
    }
    PathModelData data;
    try {
      data = pathModelDataFromJson(text);
    } catch (const std::runtime_error&) {
      ++refused;
      continue;
    }
    ++read;
    if (checkPathModelStructure(data)) continue;
    ++structured;
    const PathModel model(data);
    for (int i = 0; i <= 20; ++i) {
      const PathSample sample = model.sample(i / 20.0);
      ASSERT_TRUE(sample.position.allFinite() && sample.orientation.coeffs().allFinite()) << text;
      ASSERT_NEAR(sample.orientation.norm(), 1.0, 1e-9) << text;
    }
  }
  std::printf("path JSON fuzz: %d files, %d refused by the reader, %d read (%d pass the structure check)\n",
              kFiles, refused, read, structured);
  EXPECT_GT(refused, kFiles / 2);
  EXPECT_GT(structured, 100);
}

}  // namespace
}  // namespace robdvt
