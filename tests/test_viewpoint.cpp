#include <gtest/gtest.h>

#include "sim/viewpoint.hpp"

using namespace sb::sim;

TEST(Viewpoint, ParsesIntegersAndDecimals) {
  EXPECT_EQ(parse_viewpoint("d5a60e-20"), (Viewpoint{5, 60, -20}));
  EXPECT_EQ(parse_viewpoint("d2.5a90e-45"), (Viewpoint{2.5, 90, -45}));
  EXPECT_EQ(parse_viewpoint("d0a0e0"), (Viewpoint{0, 0, 0}));
  EXPECT_EQ(parse_viewpoint("expert"), kExpertView);
  EXPECT_EQ(parse_viewpoint("hard"), (Viewpoint{5, 60, -20}));
}

TEST(Viewpoint, PrintParseRoundTrip) {
  for (const char* spec : {"d5a60e-20", "d2.5a90e-45", "d3a90e-45", "d1a120e-30", "d6a50e-60", "d2a120e-60", "d0.1a0.25e-89.5",
                           "d10a180e0", "d0a0e-90"}) {
    EXPECT_EQ(format_viewpoint(parse_viewpoint(spec)), spec);
  }
  for (const auto& nv : paper_views()) EXPECT_EQ(parse_viewpoint(format_viewpoint(nv.view)), nv.view);
  EXPECT_EQ(format_viewpoint({3, 90, -0.0}), "d3a90e0");
}

void expect_rejected(const char* spec, const char* field_hint) {
  try {
    parse_viewpoint(spec);
    ADD_FAILURE() << spec << " was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(spec), std::string::npos) << msg;
    EXPECT_NE(msg.find(field_hint), std::string::npos) << spec << ": " << msg;
  }
}

TEST(Viewpoint, RejectsMalformedAndOutOfRange) {
  expect_rejected("d11a60e-20", "d=11");
  expect_rejected("d5a190e-20", "a=190");
  expect_rejected("d5a60e-95", "e=-95");
  expect_rejected("d5a60e20", "e=20");
  expect_rejected("d-1a60e-20", "d=-1");
  expect_rejected("x5a60e-20", "'d'");
  expect_rejected("d5e-20", "'a'");
  expect_rejected("d5a60", "'e'");
  expect_rejected("dxa60e-20", "field d");
  expect_rejected("d5.a60e-20", "field d");
  expect_rejected("d5a60e-20z", "trailing");
  expect_rejected("", "'d'");
}

TEST(Camera, ExpertViewEyeOffset) {
  const Eigen::Vector3d lookat(0.4, 0.0, 1.3);
  const CameraFrame f = camera_frame(kExpertView, lookat);
  const Eigen::Vector3d offset = f.eye - lookat;
  EXPECT_NEAR(offset.x(), 0.0, 1e-9);
  EXPECT_NEAR(offset.y(), -2.1213203, 1e-6);
  EXPECT_NEAR(offset.z(), 2.1213203, 1e-6);
  EXPECT_NEAR(f.forward.y(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(f.up.z(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(f.right.x(), 1.0, 1e-12);
  EXPECT_NEAR(f.forward.dot(f.up), 0.0, 1e-12);
}

TEST(Camera, AzimuthZeroLooksAlongX) {
  const CameraFrame f = camera_frame({2, 0, 0}, Eigen::Vector3d::Zero());
  EXPECT_NEAR(f.forward.x(), 1.0, 1e-12);
  EXPECT_NEAR(f.eye.x(), -2.0, 1e-12);
  // d = 0 renders from the minimum distance instead of inside the look-at point.
  EXPECT_NEAR((camera_frame({0, 90, -45}, Eigen::Vector3d::Zero()).eye).norm(), kMinRenderDistance, 1e-12);
}

TEST(Camera, ClipAndError) {
  EXPECT_EQ(clip_to_ranges({12, -5, 10}), (Viewpoint{10, 0, 0}));
  EXPECT_DOUBLE_EQ(viewpoint_error(kExpertView), 0.0);
  EXPECT_NEAR(viewpoint_error({5, 60, -20}), std::sqrt(0.2 * 0.2 + (30.0 / 180) * (30.0 / 180) + (25.0 / 90) * (25.0 / 90)), 1e-12);
}

TEST(Camera, ProjectionOraclesAtExpertView) {
  // sim.md 4.2: 64x64, fovy 45, (3, 90, -45).
  const Eigen::Vector3d L(0, 0, 1.3);
  const CameraFrame f = camera_frame(kExpertView, L);
  auto near = [](Eigen::Vector2d a, double col, double row) { return std::abs(a.x() - col) < 0.01 && std::abs(a.y() - row) < 0.01; };
  EXPECT_TRUE(near(project_to_pixel(f, L, 64, 64), 31.5, 31.5));
  EXPECT_TRUE(near(project_to_pixel(f, L + Eigen::Vector3d(1, 0, 0), 64, 64), 57.25, 31.5));
  EXPECT_TRUE(near(project_to_pixel(f, L + Eigen::Vector3d(0, 0, 1), 64, 64), 31.5, 7.68));
  EXPECT_TRUE(near(project_to_pixel(f, L + Eigen::Vector3d(0, 1, 0), 64, 64), 31.5, 16.76));
}
