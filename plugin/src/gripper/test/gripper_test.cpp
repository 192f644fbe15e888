// Tests for the gripper model: models/gripper.json equals the built-in default, every broken
// file gives a message naming the file and the key, and gripper_boxes places the parts where
// the frame convention of gripper.hpp says.
#include "gripper/gripper.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>

#include <unistd.h>

namespace quadgrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kGripperFile = std::string(QG_SOURCE_DIR) + "/models/gripper.json";

::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << text << "\" does not contain \"" << part << "\"";
}

// The message of the GripperError that f throws ("" and a test failure if it does not throw).
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const GripperError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no GripperError thrown";
  return "";
}

class GripperFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("qg_gripper_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    std::ifstream in(kGripperFile);
    ASSERT_TRUE(in) << kGripperFile;
    good_ = json::parse(in);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write_text(const std::string& text) {
    const std::string path = (dir_ / "gripper.json").string();
    std::ofstream(path) << text;
    return path;
  }
  std::string write_json(const json& j) { return write_text(j.dump(2)); }
  // Load a copy of the good file edited by `edit`; return the error message.
  std::string broken(const std::function<void(json&)>& edit) {
    json j = good_;
    edit(j);
    const std::string path = write_json(j);
    return error_of([&] { load_gripper(path); });
  }

  fs::path dir_;
  json good_;
};

TEST_F(GripperFileTest, BundledFileEqualsDefault) {
  const GripperModel m = load_gripper(kGripperFile);
  EXPECT_TRUE(m == default_gripper());
  EXPECT_NO_THROW(default_gripper().validate());
  // A few numbers the other stages rely on.
  EXPECT_EQ(m.stroke.max_opening_m, 0.15);
  EXPECT_EQ(m.pad.width_m, 0.020);
  EXPECT_EQ(m.pad.length_m, 0.030);
  EXPECT_EQ(m.pad.thickness_m, 0.005);
  // Every number in the file has a sources note.
  for (const char* section : {"palm", "finger", "pad", "stroke", "grip", "approach", "flange"}) {
    const json& s = good_.at(section);
    for (auto it = s.begin(); it != s.end(); ++it) {
      if (it.key() == "sources" || it.key() == "note") continue;
      EXPECT_TRUE(s.at("sources").contains(it.key())) << section << "." << it.key();
    }
  }
}

TEST_F(GripperFileTest, EqualityNoticesEveryChange) {
  GripperModel a = default_gripper();
  a.pad.stiffness_pa_per_m *= 2;
  EXPECT_TRUE(a != default_gripper());
  a = default_gripper();
  a.palm.center_m.x() = 0.001;
  EXPECT_TRUE(a != default_gripper());
}

TEST_F(GripperFileTest, PadStiffnessGivesTensOfNewtonsOnASphere) {
  // Winkler layer pressed d on a sphere of radius R (paraboloid approximation):
  // F = k * pi * R * d^2. The file's reasoning: ~31 N at R = 25 mm, d = 2 mm.
  const GripperModel m = default_gripper();
  const double F = m.pad.stiffness_pa_per_m * M_PI * 0.025 * 0.002 * 0.002;
  EXPECT_GT(F, 3.0);
  EXPECT_LT(F, 60.0);
  EXPECT_LT(F, m.grip.max_force_n);
}

TEST_F(GripperFileTest, XFGKeepsZ) {
  GripperModel m = default_gripper();
  m.flange.rotation_about_z_rad = 0.3;
  const Eigen::Isometry3d X = m.X_FG();
  EXPECT_NEAR((X.linear().col(2) - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-15);
  EXPECT_NEAR((X.translation() - Eigen::Vector3d(0, 0, 0.14)).norm(), 0.0, 1e-15);
}

TEST_F(GripperFileTest, MissingFileAndNotJson) {
  EXPECT_TRUE(Contains(error_of([&] { load_gripper((dir_ / "nope.json").string()); }),
                       "nope.json: cannot open"));
  const std::string p = write_text("{ \"palm\": ");
  EXPECT_TRUE(Contains(error_of([&] { load_gripper(p); }), "gripper.json: not valid JSON"));
}

TEST_F(GripperFileTest, NaNIsNotJson) {
  std::string text = good_.dump(2);
  const std::string key = "\"width_m\": 0.02";
  const auto at = text.find(key);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, key.size(), "\"width_m\": NaN");
  const std::string p = write_text(text);
  const std::string msg = error_of([&] { load_gripper(p); });
  EXPECT_TRUE(Contains(msg, "gripper.json: not valid JSON"));
  EXPECT_TRUE(Contains(msg, "NaN and Infinity are not JSON numbers"));
}

TEST_F(GripperFileTest, OverflowIsNotFinite) {
  std::string text = good_.dump(2);
  const std::string key = "\"length_m\": 0.03";
  const auto at = text.find(key);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, key.size(), "\"length_m\": 1e999");
  const std::string p = write_text(text);
  const std::string msg = error_of([&] { load_gripper(p); });
  // nlohmann reads 1e999 as inf or refuses it; either way the message says what is wrong.
  EXPECT_TRUE(Contains(msg, "gripper.json: pad.length_m must be finite, got inf") ||
              Contains(msg, "gripper.json: not valid JSON"))
      << msg;
}

TEST_F(GripperFileTest, MissingField) {
  EXPECT_TRUE(Contains(broken([](json& j) { j["pad"].erase("width_m"); }),
                       "gripper.json: pad.width_m is missing (expected a number)"));
  EXPECT_TRUE(Contains(broken([](json& j) { j.erase("stroke"); }),
                       "gripper.json: stroke is missing"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["palm"].erase("center_m"); }),
                       "gripper.json: palm.center_m is missing"));
}

TEST_F(GripperFileTest, WrongTypesAndUnknownKeys) {
  EXPECT_TRUE(Contains(broken([](json& j) { j["pad"]["width_m"] = "20"; }),
                       "gripper.json: pad.width_m must be a number, got string"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["palm"]["size_m"] = {0.1, 0.2}; }),
                       "gripper.json: palm.size_m must be an array of 3 numbers"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["pad"]["widht_m"] = 0.02; }),
                       "gripper.json: pad.widht_m is not a known key"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["format"] = "other"; }),
                       "gripper.json: format must be \"quadgrasp-gripper-1\""));
}

TEST_F(GripperFileTest, BadNumbers) {
  EXPECT_TRUE(Contains(broken([](json& j) { j["pad"]["width_m"] = 0; }),
                       "gripper.json: pad.width_m must be > 0, got 0"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["finger"]["thickness_m"] = -0.01; }),
                       "gripper.json: finger.thickness_m must be > 0, got -0.01"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["palm"]["size_m"][1] = -0.16; }),
                       "gripper.json: palm.size_m[1] must be > 0, got -0.16"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["stroke"]["min_opening_m"] = 0.17; }),
                       "gripper.json: stroke.min_opening_m must be < stroke.max_opening_m (0.15),"
                       " got 0.17"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["stroke"]["min_opening_m"] = -0.001; }),
                       "gripper.json: stroke.min_opening_m must be >= 0, got -0.001"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["grip"]["max_force_n"] = 0; }),
                       "gripper.json: grip.max_force_n must be > 0, got 0"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["palm"]["center_m"][2] = -0.2; }),
                       "gripper.json: palm.center_m[2] must put the palm's front face at the "
                       "finger roots"));
  EXPECT_TRUE(Contains(broken([](json& j) { j["finger"]["length_m"] = 0.03; }),
                       "gripper.json: finger.length_m must be >= pad.length_m"));
}

TEST(GripperValidate, NonFiniteStructField) {
  GripperModel m;
  m.pad.width_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(Contains(error_of([&] { m.validate("my gripper"); }),
                       "my gripper: pad.width_m must be finite, got nan"));
  m = GripperModel{};
  m.flange.tool_length_m = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(Contains(error_of([&] { m.validate(); }),
                       "gripper model: flange.tool_length_m must be finite, got inf"));
}

// ---------------------------------------------------------------------------------------------
// gripper_boxes

// Box extent along axis `a` in G (boxes are axis-aligned in G).
double lo(const GripperBox& b, int a) { return b.X_GB.translation()[a] - 0.5 * b.size[a]; }
double hi(const GripperBox& b, int a) { return b.X_GB.translation()[a] + 0.5 * b.size[a]; }

TEST(GripperBoxes, PartsWhereTheConventionSays) {
  const GripperModel m = default_gripper();
  for (double opening : {0.02, 0.09}) {
    SCOPED_TRACE(opening);
    const auto boxes = gripper_boxes(m, opening);
    ASSERT_EQ(boxes.size(), 5u);
    const GripperBox &palm = boxes[0], &f0 = boxes[1], &f1 = boxes[2], &p0 = boxes[3],
                     &p1 = boxes[4];
    EXPECT_EQ(palm.part, "palm");
    EXPECT_EQ(f0.part, "finger0");
    EXPECT_EQ(f1.part, "finger1");
    EXPECT_EQ(p0.part, "pad0");
    EXPECT_EQ(p1.part, "pad1");
    for (const auto& b : boxes) EXPECT_TRUE(b.X_GB.linear().isIdentity(0.0)) << b.part;
    const double tol = 1e-12;
    // Pad contact faces at y = -+opening/2, the layer behind them.
    EXPECT_NEAR(hi(p0, 1), -opening / 2, tol);
    EXPECT_NEAR(lo(p0, 1), -opening / 2 - m.pad.thickness_m, tol);
    EXPECT_NEAR(lo(p1, 1), +opening / 2, tol);
    EXPECT_NEAR(hi(p1, 1), +opening / 2 + m.pad.thickness_m, tol);
    // Pads centred at x = 0, z = 0, width along x, length along z.
    for (const GripperBox* p : {&p0, &p1}) {
      EXPECT_NEAR(lo(*p, 0), -m.pad.width_m / 2, tol);
      EXPECT_NEAR(hi(*p, 0), +m.pad.width_m / 2, tol);
      EXPECT_NEAR(lo(*p, 2), -m.pad.length_m / 2, tol);
      EXPECT_NEAR(hi(*p, 2), +m.pad.length_m / 2, tol);
    }
    // Fingers behind the pads, tips past the pads' far ends, roots on the palm's front face.
    EXPECT_NEAR(hi(f0, 1), lo(p0, 1), tol);
    EXPECT_NEAR(lo(f1, 1), hi(p1, 1), tol);
    for (const GripperBox* f : {&f0, &f1}) {
      EXPECT_NEAR(hi(*f, 2), m.pad.length_m / 2 + m.finger.tip_extension_m, tol);
      EXPECT_NEAR(lo(*f, 2), hi(palm, 2), tol);
      EXPECT_NEAR(f->size[1], m.finger.thickness_m, tol);
    }
    // The palm is behind everything and does not move with the opening.
    EXPECT_LT(hi(palm, 2), lo(p0, 2));
    EXPECT_NEAR(palm.X_GB.translation().z(), -0.11, tol);
  }
}

TEST(GripperBoxes, OpeningOutsideStrokeThrows) {
  const GripperModel m = default_gripper();
  EXPECT_NO_THROW(gripper_boxes(m, 0.0));
  EXPECT_NO_THROW(gripper_boxes(m, 0.15));
  try {
    gripper_boxes(m, 0.17);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(Contains(e.what(), "opening 0.17 m is outside the stroke [0, 0.15] m")) << e.what();
  }
  EXPECT_THROW(gripper_boxes(m, -0.001), std::invalid_argument);
  EXPECT_THROW(gripper_boxes(m, std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
}

}  // namespace
}  // namespace quadgrasp
