// DMC walker and cheetah (dm_control/suite/walker.xml, cheetah.xml) as planar link tables.
// Masses and inertias are computed from the capsules as MuJoCo does (sim.md 0), so the tables
// below hold only what the XML files say.
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "sim/robot_model.hpp"

namespace sb::sim {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct MassProperties {
  double mass = 0.0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about com, world axes
};

// MuJoCo's capsule mass and inertia (user_objects.cc) for a given density.
MassProperties capsule_mass_properties(const CapsuleGeom& g, double density) {
  const double r = g.radius;
  const Eigen::Vector3d axis = g.to - g.from;
  const double h = axis.norm();
  const double mass = density * std::numbers::pi * (r * r * h + 4.0 / 3.0 * r * r * r);
  const double m_sph = mass * 4.0 * r / (4.0 * r + 3.0 * h);
  const double m_cyl = mass - m_sph;
  const double i_axial = m_cyl * r * r / 2.0 + 0.4 * m_sph * r * r;
  const double i_perp = m_cyl * (3.0 * r * r + h * h) / 12.0 + 0.4 * m_sph * r * r + m_sph * h * (3.0 * r + 2.0 * h) / 8.0;
  const Eigen::Matrix3d rot = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis / h).toRotationMatrix();
  MassProperties p;
  p.mass = mass;
  p.com = 0.5 * (g.from + g.to);
  p.inertia = rot * Eigen::Vector3d(i_perp, i_perp, i_axial).asDiagonal() * rot.transpose();
  return p;
}

MassProperties combine(const std::vector<CapsuleGeom>& geoms, double density) {
  MassProperties total;
  std::vector<MassProperties> parts;
  for (const auto& g : geoms) parts.push_back(capsule_mass_properties(g, density));
  for (const auto& p : parts) {
    total.mass += p.mass;
    total.com += p.mass * p.com;
  }
  total.com /= total.mass;
  for (const auto& p : parts) {
    const Eigen::Vector3d r = p.com - total.com;
    total.inertia += p.inertia + p.mass * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
  }
  return total;
}

// Fills mass, COM and the inertia diagonal of every link from its geoms; `scale` implements
// MuJoCo's settotalmass (0 = keep the density's masses).
void fill_mass_properties(RobotSpec& spec, double density, double total_mass) {
  double sum = 0.0;
  std::vector<MassProperties> props;
  for (const auto& link : spec.links) {
    props.push_back(combine(link.geoms, density));
    sum += props.back().mass;
  }
  const double scale = total_mass > 0.0 ? total_mass / sum : 1.0;
  for (std::size_t i = 0; i < spec.links.size(); ++i) {
    auto& link = spec.links[i];
    link.mass = props[i].mass * scale;
    link.com = props[i].com;
    link.inertia = props[i].inertia.diagonal() * scale;
    link.inertia.y() += link.armature;  // joint-space armature, approximated on the link (sim.md 5.4)
  }
}

CapsuleGeom capsule_xz(double x0, double z0, double x1, double z1, double r, double y = 0.0) {
  return {{x0, y, z0}, {x1, y, z1}, r};
}

}  // namespace

int actuated_count(const RobotSpec& spec) {
  int n = 0;
  for (const auto& l : spec.links) n += l.gear != 0.0;
  return n;
}

RobotSpec walker_spec() {
  RobotSpec s;
  s.name = "walker";
  s.root_order = RootOrder::kZXPitch;
  s.physics_dt = 0.0025;
  s.substeps = 10;
  s.robot_friction = 0.7;
  s.ground_friction = 0.7;
  s.self_collision = false;
  s.floor_x_min = -2.0;
  s.floor_x_max = 498.0;

  LinkSpec torso;
  torso.name = "torso";
  torso.pivot = {0, 0, 1.3};
  torso.geoms = {capsule_xz(0, 1.0, 0, 1.6, 0.07)};
  s.links.push_back(torso);

  for (const double y : {-0.05, 0.05}) {
    const std::string side = y < 0 ? "right_" : "left_";
    const int base = static_cast<int>(s.links.size());
    auto leg_link = [&](const std::string& name, int parent, Eigen::Vector3d pivot, double lo_deg, double hi_deg,
                        double gear, CapsuleGeom geom) {
      LinkSpec l;
      l.name = side + name;
      l.parent = parent;
      l.pivot = pivot;
      l.axis_sign = -1.0;
      l.limited = true;
      l.lower = lo_deg * kDeg;
      l.upper = hi_deg * kDeg;
      l.gear = gear;
      l.damping = 0.1;
      l.armature = 0.01;
      l.geoms = {geom};
      s.links.push_back(l);
    };
    leg_link("thigh", 0, {0, y, 1.0}, -20, 100, 100, capsule_xz(0, 0.55, 0, 1.0, 0.05, y));
    leg_link("leg", base, {0, y, 0.55}, -150, 0, 50, capsule_xz(0, 0.05, 0, 0.55, 0.04, y));
    leg_link("foot", base + 1, {0, y, 0.05}, -45, 45, 20, capsule_xz(-0.04, 0.05, 0.16, 0.05, 0.05, y));
  }
  fill_mass_properties(s, 1000.0, 0.0);
  return s;
}

RobotSpec cheetah_spec() {
  RobotSpec s;
  s.name = "cheetah";
  s.root_order = RootOrder::kXZPitch;
  // Explicit springs and dampers need a small step (sim.md 5.5): 1 ms, 10 sub-steps per 10 ms.
  s.physics_dt = 0.001;
  s.substeps = 10;
  s.robot_friction = 0.4;
  s.ground_friction = 1.0;
  s.self_collision = true;
  s.floor_x_min = -2.0;
  s.floor_x_max = 198.0;
  constexpr double r = 0.046;

  LinkSpec torso;
  torso.name = "torso";
  torso.pivot = {0, 0, 0.7};
  torso.geoms = {capsule_xz(-0.5, 0.7, 0.5, 0.7, r), capsule_xz(0.4851, 0.7036, 0.7149, 0.8964, r)};
  s.links.push_back(torso);

  struct Row {
    const char* name;
    int parent;
    double px, pz, lo, hi, stiffness, damping, gear, x0, z0, x1, z1;
  };
  // pivot (x, z), range (deg), stiffness, damping, gear, geom segment (x0, z0)-(x1, z1)
  const Row rows[] = {
      {"bthigh", 0, -0.5, 0.7, -30, 60, 240, 6, 120, -0.4893, 0.6843, -0.3107, 0.4557},
      {"bshin", 1, -0.34, 0.45, -50, 50, 180, 4.5, 90, -0.3452, 0.4458, -0.6148, 0.3142},
      {"bfoot", 2, -0.62, 0.31, -230, 50, 120, 3, 60, -0.5657, 0.1222, -0.6143, 0.3038},
      {"fthigh", 0, 0.5, 0.7, -57, 0.4, 180, 4.5, 90, 0.3635, 0.4648, 0.4965, 0.6952},
      {"fshin", 4, 0.36, 0.46, -70, 50, 120, 3, 60, 0.4843, 0.2821, 0.3657, 0.4579},
      {"ffoot", 5, 0.49, 0.28, -28, 28, 60, 1.5, 30, 0.5741, 0.1520, 0.4959, 0.2680},
  };
  for (const Row& row : rows) {
    LinkSpec l;
    l.name = row.name;
    l.parent = row.parent;
    l.pivot = {row.px, 0, row.pz};
    l.axis_sign = 1.0;
    l.limited = true;
    l.lower = row.lo * kDeg;
    l.upper = row.hi * kDeg;
    l.stiffness = row.stiffness;
    l.damping = row.damping;
    l.gear = row.gear;
    l.armature = 0.1;
    l.geoms = {capsule_xz(row.x0, row.z0, row.x1, row.z1, r)};
    s.links.push_back(l);
  }
  fill_mass_properties(s, 1000.0, 14.0);  // <compiler settotalmass="14"/>
  return s;
}

}  // namespace sb::sim
