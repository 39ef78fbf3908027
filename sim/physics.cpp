#include "sim/physics.hpp"

#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sb::sim {

namespace {

btVector3 bt(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d eig(const btVector3& v) { return {v.x(), v.y(), v.z()}; }

// MuJoCo combines friction by taking the larger coefficient; Bullet multiplies by default.
btScalar max_friction(const btCollisionObject* a, const btCollisionObject* b) {
  return std::max(a->getFriction(), b->getFriction());
}

constexpr int kGroundGroup = 1;
constexpr int kRobotGroup = 2;

// MuJoCo's contact filter: parent and child never collide; other link pairs collide only when
// self-collision is on. Bullet's own DISABLE_PARENT_COLLISION flag filters every ancestor, so
// the rule is applied here instead.
struct PlanarOverlapFilter : btOverlapFilterCallback {
  const RobotSpec* spec = nullptr;
  bool needBroadphaseCollision(btBroadphaseProxy* p0, btBroadphaseProxy* p1) const override {
    if (!(p0->m_collisionFilterGroup & p1->m_collisionFilterMask) || !(p1->m_collisionFilterGroup & p0->m_collisionFilterMask))
      return false;
    const auto* c0 = btMultiBodyLinkCollider::upcast(static_cast<const btCollisionObject*>(p0->m_clientObject));
    const auto* c1 = btMultiBodyLinkCollider::upcast(static_cast<const btCollisionObject*>(p1->m_clientObject));
    if (!c0 || !c1 || c0->m_multiBody != c1->m_multiBody) return true;
    if (!spec->self_collision) return false;
    const int l0 = c0->m_link - 2, l1 = c1->m_link - 2;
    return spec->links[l0].parent != l1 && spec->links[l1].parent != l0;
  }
};

}  // namespace

struct PlanarPhysics::World {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  PlanarOverlapFilter filter;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
  btStaticPlaneShape ground_shape{btVector3(0, 0, 1), 0};
  btCollisionObject ground;
  std::unique_ptr<btMultiBody> body;
  std::vector<std::unique_ptr<btCompoundShape>> compounds;
  std::vector<std::unique_ptr<btCapsuleShapeZ>> capsules;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyJointLimitConstraint>> limits;
  // Geom end points in each link's COM frame, parallel to spec links.
  std::vector<std::vector<CapsuleGeom>> local_geoms;

  ~World() {
    for (auto& c : limits) world->removeMultiBodyConstraint(c.get());
    for (auto& c : colliders) world->removeCollisionObject(c.get());
    world->removeCollisionObject(&ground);
    if (body) world->removeMultiBody(body.get());
  }
};

PlanarPhysics::PlanarPhysics(RobotSpec spec) : spec_(std::move(spec)) {
  for (std::size_t i = 0; i < spec_.links.size(); ++i)
    if (spec_.links[i].gear != 0.0) actuated_.push_back(static_cast<int>(i));
  gCalculateCombinedFrictionCallback = &max_friction;
  reset(Eigen::VectorXd::Zero(dof()), Eigen::VectorXd::Zero(dof()));
}

PlanarPhysics::~PlanarPhysics() = default;

void PlanarPhysics::reset(const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
  if (q.size() != dof() || qd.size() != dof()) throw std::invalid_argument("PlanarPhysics::reset: wrong state size");
  world_.reset();
  auto w = std::make_unique<World>();
  w->filter.spec = &spec_;
  w->world = std::make_unique<btMultiBodyDynamicsWorld>(&w->dispatcher, &w->broadphase, &w->solver, &w->config);
  btMultiBodyDynamicsWorld& world = *w->world;
  world.setGravity(btVector3(0, 0, -9.81));
  world.getPairCache()->setOverlapFilterCallback(&w->filter);
  world.getDispatchInfo().m_deterministicOverlappingPairs = true;
  btContactSolverInfo& info = world.getSolverInfo();
  info.m_numIterations = 30;  // default 10 is soft and jittery; 50 costs 35% more physics time
  info.m_erp = 0.2;
  info.m_erp2 = 0.2;
  info.m_frictionERP = 0.2;
  info.m_globalCfm = 0.0;
  info.m_splitImpulse = false;  // not implemented for multibodies: limit corrections would be lost
  info.m_restitution = 0.0;
  info.m_leastSquaresResidualThreshold = 1e-7;  // stop iterating once converged
  // m_solverMode keeps the constructor's SOLVER_USE_2_FRICTION_DIRECTIONS (needed for x friction).

  w->ground.setCollisionShape(&w->ground_shape);
  w->ground.setFriction(spec_.ground_friction);
  w->ground.setRestitution(0.0);
  world.addCollisionObject(&w->ground, kGroundGroup, kRobotGroup);

  const int n_links = static_cast<int>(spec_.links.size());
  w->body = std::make_unique<btMultiBody>(n_links + 2, 0.0, btVector3(0, 0, 0), /*fixedBase=*/true, /*canSleep=*/false);
  btMultiBody& mb = *w->body;
  const btQuaternion identity(0, 0, 0, 1);
  const btVector3 zero(0, 0, 0);
  mb.setupPrismatic(0, 0.0, zero, -1, identity, btVector3(1, 0, 0), zero, zero, false);
  mb.setupPrismatic(1, 0.0, zero, 0, identity, btVector3(0, 0, 1), zero, zero, false);
  for (int i = 0; i < n_links; ++i) {
    const LinkSpec& l = spec_.links[i];
    const Eigen::Vector3d parent_com = l.parent < 0 ? Eigen::Vector3d::Zero() : spec_.links[l.parent].com;
    const int parent = l.parent < 0 ? 1 : bullet_link(l.parent);
    mb.setupRevolute(bullet_link(i), l.mass, bt(l.inertia), parent, identity, btVector3(0, l.axis_sign, 0),
                     bt(l.pivot - parent_com), bt(l.com - l.pivot), false);
  }
  mb.finalizeMultiDof();
  mb.setBasePos(zero);
  mb.setWorldToBaseRot(identity);
  mb.setLinearDamping(0.0);   // defaults of 0.04 act as fake drag on every link
  mb.setAngularDamping(0.0);
  mb.setMaxCoordinateVelocity(1000.0);  // default 100 silently clamps joint speeds in impacts
  mb.setHasSelfCollision(spec_.self_collision);
  mb.setUseGyroTerm(true);
  for (int j = 0; j < dof(); ++j) {
    mb.setJointPos(j, q[j]);
    mb.setJointVel(j, qd[j]);
  }
  world.addMultiBody(&mb);

  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_m;
  mb.forwardKinematics(scratch_q, scratch_m);

  w->local_geoms.resize(n_links);
  for (int i = 0; i < n_links; ++i) {
    const LinkSpec& l = spec_.links[i];
    auto compound = std::make_unique<btCompoundShape>();
    for (const CapsuleGeom& g : l.geoms) {
      // At qpos0 links are world-aligned, so COM-relative world offsets are link-frame offsets.
      const CapsuleGeom local{g.from - l.com, g.to - l.com, g.radius};
      w->local_geoms[i].push_back(local);
      const Eigen::Vector3d axis = (g.to - g.from).normalized();
      const Eigen::Quaterniond rot = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis);
      auto capsule = std::make_unique<btCapsuleShapeZ>(g.radius, (g.to - g.from).norm());
      btTransform child(btQuaternion(rot.x(), rot.y(), rot.z(), rot.w()), bt(0.5 * (local.from + local.to)));
      compound->addChildShape(child, capsule.get());
      w->capsules.push_back(std::move(capsule));
    }
    auto collider = std::make_unique<btMultiBodyLinkCollider>(&mb, bullet_link(i));
    collider->setCollisionShape(compound.get());
    collider->setFriction(spec_.robot_friction);
    collider->setRestitution(0.0);
    collider->setRollingFriction(0.0);
    collider->setSpinningFriction(0.0);
    collider->setActivationState(DISABLE_DEACTIVATION);
    world.addCollisionObject(collider.get(), kRobotGroup, kGroundGroup | (spec_.self_collision ? kRobotGroup : 0));
    mb.getLink(bullet_link(i)).m_collider = collider.get();
    w->compounds.push_back(std::move(compound));
    w->colliders.push_back(std::move(collider));
  }
  mb.updateCollisionObjectWorldTransforms(scratch_q, scratch_m);

  // Limits must be created after finalizeMultiDof (bullet3 #401).
  for (int i = 0; i < n_links; ++i) {
    const LinkSpec& l = spec_.links[i];
    if (!l.limited) continue;
    auto c = std::make_unique<btMultiBodyJointLimitConstraint>(&mb, bullet_link(i), l.lower, l.upper);
    world.addMultiBodyConstraint(c.get());
    w->limits.push_back(std::move(c));
  }
  world_ = std::move(w);
  time_ = 0.0;
}

void PlanarPhysics::apply_joint_torques(const double* ctrl) {
  btMultiBody& mb = *world_->body;
  std::size_t a = 0;
  for (int i = 0; i < static_cast<int>(spec_.links.size()); ++i) {
    const LinkSpec& l = spec_.links[i];
    const int j = bullet_link(i);
    double tau = -l.damping * mb.getJointVel(j) - l.stiffness * mb.getJointPos(j);
    if (l.gear != 0.0) tau += l.gear * std::clamp(ctrl ? ctrl[a++] : 0.0, -1.0, 1.0);
    if (tau != 0.0) mb.addJointTorque(j, tau);
  }
}

void PlanarPhysics::step(const double* ctrl) {
  for (int s = 0; s < spec_.substeps; ++s) {
    apply_joint_torques(ctrl);
    world_->world->stepSimulation(spec_.physics_dt, 0);  // exactly one internal step per call
    time_ += spec_.physics_dt;
  }
}

Eigen::VectorXd PlanarPhysics::q() const {
  Eigen::VectorXd out(dof());
  for (int j = 0; j < dof(); ++j) out[j] = world_->body->getJointPos(j);
  return out;
}

Eigen::VectorXd PlanarPhysics::qd() const {
  Eigen::VectorXd out(dof());
  for (int j = 0; j < dof(); ++j) out[j] = world_->body->getJointVel(j);
  return out;
}

Eigen::Isometry3d PlanarPhysics::link_pose(int link) const {
  const btTransform& t = world_->colliders[link]->getWorldTransform();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const btMatrix3x3& b = t.getBasis();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) pose.linear()(r, c) = b[r][c];
  pose.translation() = eig(t.getOrigin());
  return pose;
}

std::vector<CapsuleGeom> PlanarPhysics::world_geoms() const {
  std::vector<CapsuleGeom> out;
  for (int i = 0; i < static_cast<int>(spec_.links.size()); ++i) {
    const Eigen::Isometry3d pose = link_pose(i);
    for (const CapsuleGeom& g : world_->local_geoms[i]) out.push_back({pose * g.from, pose * g.to, g.radius});
  }
  return out;
}

double PlanarPhysics::lowest_point() const {
  double lowest = std::numeric_limits<double>::infinity();
  for (const CapsuleGeom& g : world_geoms()) lowest = std::min({lowest, g.from.z() - g.radius, g.to.z() - g.radius});
  return lowest;
}

double PlanarPhysics::total_mass() const {
  double m = 0.0;
  for (const auto& l : spec_.links) m += l.mass;
  return m;
}

Eigen::Vector3d PlanarPhysics::com_position() const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < static_cast<int>(spec_.links.size()); ++i) sum += spec_.links[i].mass * link_pose(i).translation();
  return sum / total_mass();
}

Eigen::Vector3d PlanarPhysics::com_velocity() const {
  const btMultiBody& mb = *world_->body;
  const int n = mb.getNumLinks() + 1;
  btAlignedObjectArray<btVector3> omega, vel;
  omega.resize(n);
  vel.resize(n);
  mb.compTreeLinkVelocities(&omega[0], &vel[0]);  // link COM velocities in link frames
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < static_cast<int>(spec_.links.size()); ++i)
    sum += spec_.links[i].mass * (link_pose(i).linear() * eig(vel[bullet_link(i) + 1]));
  return sum / total_mass();
}

bool PlanarPhysics::healthy() const {
  const Eigen::VectorXd pos = q(), vel = qd();
  return pos.allFinite() && vel.allFinite() && vel.cwiseAbs().maxCoeff() < 1e3;
}

}  // namespace sb::sim
