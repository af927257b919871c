#include "particles/particle_system.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <string>
#include <unordered_map>

#include <btBulletDynamicsCommon.h>

#include "core/error.h"
#include "particles/bullet_convert.h"
#include "particles/collision_mesh.h"
#include "particles/merge.h"
#include "particles/spawn.h"

namespace terracut {

namespace {

// What a collision object is, in btCollisionObject::getUserIndex().
constexpr int kTerrain = 1;
constexpr int kTool = 2;
constexpr int kParticle = 3;

// A contact "touches" when its signed distance is below this fraction of the radius: a
// geometric tolerance for Bullet's contact margins, not a physical parameter.
constexpr double kTouchFraction = 0.05;
// Largest union-sphere radius of a merge, in particle radii (merge.h): a particle resting
// on the surface needs a sphere a little larger than itself; 4 r also covers a particle in a
// small hollow. Beyond that the particle stays alive and is retried in the next step.
constexpr double kMergeRadiusFactor = 4.0;

using bullet::bt;
using bullet::eig;

/// The pose a body moving with (v, omega) had `h` seconds before `pose` (world-frame omega:
/// R(t - h) = exp(-omega h) R(t)).
void poseBefore(const ToolState& s, double h, Vec3& position, Quat& rotation) {
  position = s.pose.position - s.velocity * h;
  const double w = s.angular_velocity.norm();
  rotation = s.pose.rotation;
  if (w > 0.0) rotation = Quat(Eigen::AngleAxisd(-w * h, s.angular_velocity / w)) * s.pose.rotation;
}

}  // namespace

// Bullet objects. Members are destroyed in reverse order: bodies before the world, the world
// before the solver, broadphase, dispatcher and configuration it uses.
struct ParticleSystem::Impl {
  struct Chunk {
    std::vector<btScalar> vertices;  ///< x, y, z per vertex [m]
    std::vector<int> indices;        ///< 3 per triangle
    std::unique_ptr<btTriangleIndexVertexArray> array;
    std::unique_ptr<btBvhTriangleMeshShape> shape;
    std::unique_ptr<btCollisionObject> object;
  };

  std::unique_ptr<btDefaultCollisionConfiguration> collision_config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver;
  std::unique_ptr<btDiscreteDynamicsWorld> world;
  std::unique_ptr<btSphereShape> sphere;
  btVector3 inertia;
  std::map<ChunkKey, Chunk> chunks;
  bool terrain_synced = false;

  // Tool: shape pieces and the kinematic body.
  std::vector<std::unique_ptr<btBoxShape>> tool_boxes;
  std::unique_ptr<btCompoundShape> tool_compound;
  std::vector<btScalar> tool_vertices;
  std::vector<int> tool_indices;
  std::unique_ptr<btTriangleIndexVertexArray> tool_array;
  std::unique_ptr<btBvhTriangleMeshShape> tool_mesh;
  std::unique_ptr<btRigidBody> tool_body;

  ~Impl() {
    if (tool_body) world->removeRigidBody(tool_body.get());
    for (auto& [key, c] : chunks) world->removeCollisionObject(c.object.get());
    for (int n = world->getNumCollisionObjects() - 1; n >= 0; --n) {
      btCollisionObject* o = world->getCollisionObjectArray()[n];
      if (o->getUserIndex() != kParticle) continue;
      world->removeCollisionObject(o);
      delete o;
    }
  }

  void removeChunk(std::map<ChunkKey, Chunk>::iterator it) {
    world->removeCollisionObject(it->second.object.get());
    chunks.erase(it);
  }
};

ParticleSystem::ParticleSystem(const ParticleConfig& config, const Vec3& gravity,
                               const SparseGrid& grid, VolumeEstimator estimator)
    : config_(config), gravity_(gravity), estimator_(estimator) {
  // The ranges are guaranteed by the scene schema (particles.*, docs/scene_keys.md): asserted,
  // not re-validated.
  assert(config.radius > 0.0 && config.density > 0.0 && config.max_count >= 0);
  assert(config.friction >= 0.0 && config.rolling_friction >= 0.0 && config.spawn_gap >= 0.0);
  assert(config.rest_speed >= 0.0 && config.rest_time >= 0.0);
  assert(config.spawn_layers >= 1 && config.solver_iterations >= 1 && config.substeps >= 1);

  const double r = config.radius;
  particle_volume_ = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  mass_ = config.density * particle_volume_;
  grid_box_.lo = grid.origin();
  grid_box_.hi = grid.position(grid.dims().x() - 1, grid.dims().y() - 1, grid.dims().z() - 1);
  bullet_origin_ = SparseGrid::floatOrigin(grid.origin());
  rebased_ = !bullet_origin_.isZero();

  impl_ = std::make_unique<Impl>();
  Impl& m = *impl_;
  m.collision_config = std::make_unique<btDefaultCollisionConfiguration>();
  m.dispatcher = std::make_unique<btCollisionDispatcher>(m.collision_config.get());
  m.broadphase = std::make_unique<btDbvtBroadphase>();
  m.solver = std::make_unique<btSequentialImpulseConstraintSolver>();
  m.world = std::make_unique<btDiscreteDynamicsWorld>(m.dispatcher.get(), m.broadphase.get(),
                                                      m.solver.get(), m.collision_config.get());
  m.world->setGravity(bt(gravity));
  btContactSolverInfo& info = m.world->getSolverInfo();
  info.m_numIterations = config.solver_iterations;
  // Two friction directions per contact: both friction impulses are then recorded in the
  // manifold points (m_appliedImpulseLateral1/2), which the force sums need.
  info.m_solverMode |= SOLVER_USE_2_FRICTION_DIRECTIONS;
  m.sphere = std::make_unique<btSphereShape>(btScalar(r));
  m.inertia = btVector3(0, 0, 0);
  m.sphere->calculateLocalInertia(btScalar(mass_), m.inertia);
}

ParticleSystem::~ParticleSystem() = default;

// ---- friction per body (see the header: Bullet multiplies friction coefficients) ----
static void setMaterial(btCollisionObject& o, const ParticleConfig& c) {
  const double mu = std::sqrt(c.friction);
  o.setFriction(btScalar(mu));
  o.setRollingFriction(btScalar(mu > 0.0 ? c.rolling_friction / (2.0 * mu) : 0.0));
  o.setRestitution(0);
}

// ---- terrain ----

void ParticleSystem::setTerrainChunk(const ChunkKey& key, const TriangleMesh* mesh, const Vec3& origin) {
  Impl& m = *impl_;
  auto it = m.chunks.find(key);
  if (it != m.chunks.end()) m.removeChunk(it);
  if (!mesh || mesh->triangleCount() == 0) return;
  // Planar chunks collide as a fan over their outline: the same surface in a few triangles
  // (particles/collision_mesh.h), so a sphere tests ~1 triangle instead of ~50.
  TriangleMesh simple;
  if (simplifyPlanarChunk(*mesh, simple)) mesh = &simple;
  Impl::Chunk& c = m.chunks[key];
  c.vertices.resize(mesh->positions.size() * 3);
  for (size_t n = 0; n < mesh->positions.size(); ++n)
    for (int a = 0; a < 3; ++a) {
      const double shift = origin[a] - bullet_origin_[a];  // 0 when the mesher's frame is Bullet's
      c.vertices[3 * n + a] = shift == 0.0 ? btScalar(mesh->positions[n][a]) : btScalar(double(mesh->positions[n][a]) + shift);
    }
  c.indices.assign(mesh->indices.begin(), mesh->indices.end());
  c.array = std::make_unique<btTriangleIndexVertexArray>(
      int(mesh->triangleCount()), c.indices.data(), int(3 * sizeof(int)), int(mesh->positions.size()),
      c.vertices.data(), int(3 * sizeof(btScalar)));
  c.shape = std::make_unique<btBvhTriangleMeshShape>(c.array.get(), true);
  c.object = std::make_unique<btCollisionObject>();
  c.object->setCollisionShape(c.shape.get());
  c.object->setUserIndex(kTerrain);
  setMaterial(*c.object, config_);
  m.world->addCollisionObject(c.object.get());
}

void ParticleSystem::syncTerrain(const ChunkedMesher& mesher) {
  Impl& m = *impl_;
  if (!m.terrain_synced) {
    while (!m.chunks.empty()) m.removeChunk(m.chunks.begin());
    for (const auto& [key, mesh] : mesher.chunks()) setTerrainChunk(key, &mesh, mesher.positionOrigin());
    m.terrain_synced = true;
    return;
  }
  for (const ChunkKey& key : mesher.changedChunks())
    setTerrainChunk(key, mesher.chunkMesh(key), mesher.positionOrigin());
}

size_t ParticleSystem::terrainChunkCount() const { return impl_->chunks.size(); }

size_t ParticleSystem::terrainCollisionTriangles() const {
  size_t n = 0;
  for (const auto& [key, c] : impl_->chunks) n += c.indices.size() / 3;
  return n;
}

// ---- tool ----

void ParticleSystem::setTool(const ToolShape& shape, const ToolState& state) {
  Impl& m = *impl_;
  tool_state_ = state;
  if (tool_shape_ == &shape && m.tool_body) return;
  if (m.tool_body) {
    m.world->removeRigidBody(m.tool_body.get());
    m.tool_body.reset();
  }
  m.tool_compound.reset();
  m.tool_boxes.clear();
  m.tool_mesh.reset();
  m.tool_array.reset();
  tool_shape_ = &shape;
  carries_ = shape.carryRegion(&carry_region_);
  btCollisionShape* cs = nullptr;
  const std::vector<Aabb> boxes = shape.boxes();
  if (!boxes.empty()) {
    // A box, or a union of boxes (a bucket's plates): one btBoxShape per box, offset to its
    // centre (a plate's box is not centred on the tool's origin).
    m.tool_compound = std::make_unique<btCompoundShape>();
    for (const Aabb& b : boxes) {
      const Vec3 half = 0.5 * (b.hi - b.lo);
      auto box = std::make_unique<btBoxShape>(bt(half));
      // Bullet's default 0.04 m margin lies inside the box and must not exceed a thin plate's
      // half thickness; the outer size stays exact whatever the margin.
      box->setMargin(btScalar(std::min(0.04, 0.2 * half.minCoeff())));
      btTransform child;
      child.setIdentity();
      child.setOrigin(bt(0.5 * (b.lo + b.hi)));
      m.tool_compound->addChildShape(child, box.get());
      m.tool_boxes.push_back(std::move(box));
    }
    for (const Vec3& local : carried_local_) addCarriedSphere(local);  // a new shape keeps the carried soil
    cs = m.tool_compound.get();
  } else {
    std::vector<Vec3> v;
    std::vector<int> idx;
    shape.triangles(v, idx);
    if (idx.empty()) throw Error("ParticleSystem::setTool: the tool shape has no triangles");
    m.tool_vertices.resize(v.size() * 3);
    for (size_t n = 0; n < v.size(); ++n)
      for (int a = 0; a < 3; ++a) m.tool_vertices[3 * n + a] = btScalar(v[n][a]);
    m.tool_indices = idx;
    m.tool_array = std::make_unique<btTriangleIndexVertexArray>(
        int(idx.size() / 3), m.tool_indices.data(), int(3 * sizeof(int)), int(v.size()),
        m.tool_vertices.data(), int(3 * sizeof(btScalar)));
    m.tool_mesh = std::make_unique<btBvhTriangleMeshShape>(m.tool_array.get(), true);
    cs = m.tool_mesh.get();
  }
  btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, cs, btVector3(0, 0, 0));
  info.m_startWorldTransform = bt(Pose{toBullet(state.pose.position), state.pose.rotation});
  m.tool_body = std::make_unique<btRigidBody>(info);
  m.tool_body->setCollisionFlags(m.tool_body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
  m.tool_body->setActivationState(DISABLE_DEACTIVATION);
  m.tool_body->setUserIndex(kTool);
  setMaterial(*m.tool_body, config_);
  m.world->addRigidBody(m.tool_body.get());
}

// ---- spawning ----

long ParticleSystem::addParticle(const Vec3& position, const Vec3& velocity) {
  if (int(particles_.size()) >= config_.max_count) return -1;
  const uint64_t id = next_id_++;
  addBody(id, position, velocity);
  volumes_.deposited += particle_volume_;
  ++volumes_.spawned;
  refreshVolumes();
  return long(id);
}

void ParticleSystem::addBody(uint64_t id, const Vec3& position, const Vec3& velocity) {
  Impl& m = *impl_;
  btRigidBody::btRigidBodyConstructionInfo info(btScalar(mass_), nullptr, m.sphere.get(), m.inertia);
  info.m_startWorldTransform = bt(Pose{toBullet(position), Quat::Identity()});
  auto* body = new btRigidBody(info);
  setMaterial(*body, config_);
  body->setLinearVelocity(bt(velocity));
  // Sleep only below the merge speed, so that sleeping never hides motion the rest test sees.
  body->setSleepingThresholds(btScalar(config_.rest_speed), btScalar(config_.rest_speed / config_.radius));
  // Continuous collision for fast particles (more than a radius per step).
  body->setCcdMotionThreshold(btScalar(config_.radius));
  body->setCcdSweptSphereRadius(btScalar(0.9 * config_.radius));
  body->setUserIndex(kParticle);
  body->setUserIndex2(int(id & 0x7fffffff));
  m.world->addRigidBody(body);
  Particle p;
  p.id = id;
  p.body = body;
  particles_.push_back(p);
}

int ParticleSystem::deposit(const std::vector<SliceRecord>& slices, const std::map<int, double>& removed,
                            const SparseGrid& grid) {
  for (const auto& [index, v] : removed) {
    if (!(v >= 0.0))
      throw Error("ParticleSystem::deposit: negative removed volume " + std::to_string(v) + " for slice " +
                  std::to_string(index));
    reservoir_[index] += v;
    volumes_.deposited += v;
  }
  const double r = config_.radius, gap = config_.spawn_gap;
  const double clear = 2.0 * r + gap;  // centre distance between two particles
  const Vec3 up = -gravity_.normalized();
  // Spatial hash of particle centres (cell = clear), for lookups only: the spawn order does
  // not depend on the hash's iteration order.
  auto cellKey = [&](const Vec3& p) {
    const int64_t i = int64_t(std::floor(p.x() / clear)) & 0x1fffff;
    const int64_t j = int64_t(std::floor(p.y() / clear)) & 0x1fffff;
    const int64_t k = int64_t(std::floor(p.z() / clear)) & 0x1fffff;
    return uint64_t((i << 42) | (j << 21) | k);
  };
  std::unordered_map<uint64_t, std::vector<Vec3>> hash;
  for (const Particle& p : particles_) {
    const Vec3 c = fromBullet(eig(p.body->getCenterOfMassPosition()));
    hash[cellKey(c)].push_back(c);
  }
  auto freeOfParticles = [&](const Vec3& c) {
    for (int di = -1; di <= 1; ++di)
      for (int dj = -1; dj <= 1; ++dj)
        for (int dk = -1; dk <= 1; ++dk) {
          auto it = hash.find(cellKey(c + clear * Vec3(di, dj, dk)));
          if (it == hash.end()) continue;
          for (const Vec3& q : it->second)
            if ((q - c).squaredNorm() < clear * clear) return false;
        }
    return true;
  };
  auto freeOfTool = [&](const Vec3& c) {
    if (!tool_shape_) return true;
    return tool_shape_->sdf(tool_state_.pose.toLocal(c), nullptr) > r + gap;
  };

  int spawned = 0;
  for (const SliceRecord& s : slices) {
    if (!s.active) continue;
    auto it = reservoir_.find(s.index);
    if (it == reservoir_.end()) continue;
    if (it->second < particle_volume_ || int(particles_.size()) >= config_.max_count) continue;
    const std::vector<Vec3> cand = spawnCandidates(s, r, gap, config_.spawn_layers, up);
    size_t next = 0;
    while (it->second >= particle_volume_ && int(particles_.size()) < config_.max_count) {
      bool found = false;
      for (; next < cand.size(); ++next) {
        const Vec3& c = cand[next];
        if (freeOfParticles(c) && freeOfTool(c) && clearOfSoil(grid, c, r)) {
          found = true;
          break;
        }
      }
      if (!found) break;
      const Vec3 c = cand[next];
      // Issue 12: the particle moves with the failing wedge it stands for (v_w of Eq. 3's
      // decomposition), not with the tool.
      const Vec3 v = tool_shape_ ? s.wedge_velocity : Vec3::Zero();
      addParticle(c, v);
      volumes_.deposited -= particle_volume_;  // addParticle counts it; it came from the reservoir
      it->second -= particle_volume_;
      hash[cellKey(c)].push_back(c);
      ++spawned;
    }
  }
  refreshVolumes();
  return spawned;
}

// ---- stepping ----

void ParticleSystem::gatherContacts(double dt, bool first_substep) {
  Impl& m = *impl_;
  if (first_substep) {
    terrain_contacts_.clear();
    tool_contacts_.clear();
    tool_force_ = Vec3::Zero();
  }
  for (Particle& p : particles_) p.touches_terrain = p.touches_tool = false;
  const double touch = kTouchFraction * config_.radius;
  auto particleOf = [&](const btCollisionObject* o) -> Particle* {
    const uint64_t low = uint64_t(o->getUserIndex2());
    // Particles are sorted by id; ids are unique in their low 31 bits among live ones
    // unless 2^31 particles were created, which max_count rules out in practice.
    auto it = std::lower_bound(particles_.begin(), particles_.end(), low,
                               [](const Particle& a, uint64_t v) { return (a.id & 0x7fffffff) < v; });
    if (it != particles_.end() && (it->id & 0x7fffffff) == low) return &*it;
    for (Particle& q : particles_)
      if (q.body == o) return &q;
    return nullptr;
  };
  const int nm = m.dispatcher->getNumManifolds();
  for (int n = 0; n < nm; ++n) {
    const btPersistentManifold* man = m.dispatcher->getManifoldByIndexInternal(n);
    const int nc = man->getNumContacts();
    if (nc == 0) continue;
    const btCollisionObject* a = man->getBody0();
    const btCollisionObject* b = man->getBody1();
    const int ka = a->getUserIndex(), kb = b->getUserIndex();
    if (ka != kParticle && kb != kParticle) continue;
    const bool particle_is_a = ka == kParticle;
    const int other = particle_is_a ? kb : ka;
    if (other != kTerrain && other != kTool) {
      continue;  // particle-particle: their load reaches the terrain through the bottom layer
    }
    Particle* p = particleOf(particle_is_a ? a : b);
    for (int c = 0; c < nc; ++c) {
      const btManifoldPoint& pt = man->getContactPoint(c);
      // Impulse on body A over this (sub-)step: normal along m_normalWorldOnB (from B to A)
      // plus the two friction impulses along their recorded directions.
      const btVector3 j = pt.m_normalWorldOnB * pt.getAppliedImpulse() +
                          pt.m_lateralFrictionDir1 * pt.m_appliedImpulseLateral1 +
                          pt.m_lateralFrictionDir2 * pt.m_appliedImpulseLateral2;
      // Force on the non-particle body: it is -j when it is B, +j when it is A.
      const Vec3 f = (particle_is_a ? -1.0 : 1.0) * eig(j) / dt;
      const Vec3 at = fromBullet(eig(particle_is_a ? pt.getPositionWorldOnB() : pt.getPositionWorldOnA()));
      const bool touching = pt.getDistance() <= touch;
      if (other == kTerrain) {
        terrain_contacts_.push_back({at, f});
        if (p && touching) p->touches_terrain = true;
      } else {
        tool_contacts_.emplace_back(at, f);
        tool_force_ += f;
        if (p && touching) p->touches_tool = true;
      }
    }
  }
}

void ParticleSystem::step(double dt, SparseGrid& grid) {
  if (!(dt > 0.0)) throw Error("ParticleSystem::step: dt must be > 0, got " + std::to_string(dt));
  Impl& m = *impl_;
  const int ns = config_.substeps;
  const double h = dt / ns;
  releaseTurned(dt);
  for (int s = 0; s < ns; ++s) {
    if (m.tool_body) {
      // Sub-step s ends (ns - 1 - s) h before the step's end pose.
      Vec3 p1, p0;
      Quat q1, q0;
      poseBefore(tool_state_, (ns - 1 - s) * h, p1, q1);
      poseBefore(tool_state_, (ns - s) * h, p0, q0);
      m.tool_body->setWorldTransform(bt(Pose{toBullet(p1), q1}));
      m.tool_body->setInterpolationWorldTransform(bt(Pose{toBullet(p0), q0}));
    }
    m.world->stepSimulation(btScalar(h), 0);
    gatherContacts(dt, s == 0);
  }

  // Rest timers, leavers, carrying and merging, in creation order. A particle is held by the
  // tool when its centre lies in the tool's cavity (a bucket's, ToolShape::carryRegion), it
  // touches the tool (its walls or the carried soil, which is part of the tool's body) and not
  // the terrain, and it is slower than rest_speed relative to the tool (the tool's velocity at
  // its centre); held for rest_time, it joins the carried soil. Any other particle rests when
  // slower than rest_speed, and merges into the terrain when it touches it and not the tool
  // (docs/model.md section 6).
  std::vector<size_t> remove;
  for (size_t n = 0; n < particles_.size(); ++n) {
    Particle& p = particles_[n];
    const Vec3 c = fromBullet(eig(p.body->getCenterOfMassPosition()));
    const Vec3 v = eig(p.body->getLinearVelocity());
    const double speed = v.norm();
    p.rest_time = speed < config_.rest_speed ? p.rest_time + dt : 0.0;
    bool held = false;
    Vec3 local = Vec3::Zero();
    if (carries_ && p.touches_tool && !p.touches_terrain) {
      local = tool_state_.pose.toLocal(c);
      const bool in_cavity =
          (local.array() > carry_region_.lo.array()).all() && (local.array() < carry_region_.hi.array()).all();
      const Vec3 v_tool = tool_state_.velocity + tool_state_.angular_velocity.cross(c - tool_state_.pose.position);
      held = in_cavity && (v - v_tool).norm() < config_.rest_speed;
    }
    p.carry_time = held ? p.carry_time + dt : 0.0;
    if (c.z() < grid_box_.lo.z() || c.x() < grid_box_.lo.x() || c.x() > grid_box_.hi.x() ||
        c.y() < grid_box_.lo.y() || c.y() > grid_box_.hi.y()) {
      volumes_.lost += particle_volume_;
      ++volumes_.lost_count;
      remove.push_back(n);
      continue;
    }
    if (held && p.carry_time >= config_.rest_time) {
      carried_local_.push_back(local);  // refreshVolumes() counts it
      carried_id_.push_back(p.id);
      carried_down_.push_back(toolLocalDown());
      addCarriedSphere(local);
      remove.push_back(n);
      continue;
    }
    if (p.rest_time >= config_.rest_time && p.touches_terrain && !p.touches_tool) {
      const MergeResult r = mergeSphereVolume(grid, estimator_, c, particle_volume_ + merge_carry_,
                                              kMergeRadiusFactor * config_.radius);
      if (!r.merged) continue;
      volumes_.merged += r.added;
      merge_carry_ = r.residual;
      ++volumes_.merged_count;
      remove.push_back(n);
    }
  }
  // The carried soil's weight, m g per carried particle, acts on the tool at the carried
  // particles' mean position in the tool frame (quasi-static: no inertial forces).
  if (!carried_local_.empty()) {
    Vec3 sum = Vec3::Zero();
    for (const Vec3& local : carried_local_) sum += local;
    const Vec3 weight = mass_ * double(carried_local_.size()) * gravity_;
    const Vec3 at = tool_state_.pose.toWorld(sum / double(carried_local_.size()));
    tool_contacts_.emplace_back(at, weight);
    tool_force_ += weight;
  }
  for (auto it = remove.rbegin(); it != remove.rend(); ++it) removeParticle(*it);
  refreshVolumes();
}

// The carried particle stays a sphere of the tool's collision compound, fixed at `local` in the
// tool frame: the soil in a bucket takes its room, so what comes after rests on it (or, the
// cavity full, spills), and the contacts on it are contacts on the tool. Only a tool with
// boxes has a compound; a tool with a cavity has boxes (ToolShape::carryRegion).
void ParticleSystem::addCarriedSphere(const Vec3& local) {
  Impl& m = *impl_;
  if (!m.tool_compound) return;
  btTransform at;
  at.setIdentity();
  at.setOrigin(bt(local));
  m.tool_compound->addChildShape(at, m.sphere.get());
}

Vec3 ParticleSystem::toolLocalDown() const {
  const double g = gravity_.norm();
  return g > 0.0 ? Vec3(tool_state_.pose.rotation.conjugate() * (gravity_ / g)) : Vec3(Vec3::Zero());
}

// The carried soil is static in the tool's frame only while gravity keeps its direction in
// that frame: once the tool has turned, relative to gravity, by more than the rest angle of a
// sphere on a face since one of the carried particles was carried, the whole load is given
// back to Bullet as live particles where they lie, moving with the tool (docs/model.md
// section 6). Bullet then decides what rolls, slides or falls out and what stays (carried
// again once at rest). The whole load, because the carried particles hold each other up: one
// released alone would leave those resting on it fixed in the air. The rest angle: a sphere
// of radius r on a face tilted by theta stays at rest while both contact limits hold,
// friction f = m g sin(theta) <= mu N and rolling resistance f r <= lambda N (N = m g
// cos(theta)), so tan(theta) <= min(mu, lambda / r): 11.3 deg at the defaults (mu 0.6, lambda
// 0.02 m, r 0.1 m), rolling first. A smaller turn cannot start a sphere resting on a face
// square to gravity; one that rested on a tilted face is held at most that angle too long,
// one held by a wall or by other particles is released early and carried again.
void ParticleSystem::releaseTurned(double dt) {
  if (carried_local_.empty()) return;
  const Vec3 down = toolLocalDown();
  if (down.squaredNorm() == 0.0) return;  // no gravity: nothing to turn from
  const double tan_rest = std::min(config_.friction, config_.rolling_friction / config_.radius);
  // Turns under 1e-6 rad are round-off of a tool that keeps its orientation (tan_rest 0: a
  // sphere without friction rests on no tilted face).
  const double cos_release = std::min(1.0 / std::sqrt(1.0 + tan_rest * tan_rest), std::cos(1e-6));
  if (std::none_of(carried_down_.begin(), carried_down_.end(), [&](const Vec3& d) { return down.dot(d) < cos_release; }))
    return;
  // The bodies start where the spheres were at the step's start, moving with the tool there.
  Vec3 p0;
  Quat q0;
  poseBefore(tool_state_, dt, p0, q0);
  for (size_t i = 0; i < carried_local_.size(); ++i) {
    const Vec3 c = q0 * carried_local_[i] + p0;
    const Vec3 v = tool_state_.velocity + tool_state_.angular_velocity.cross(c - p0);
    addBody(carried_id_[i], c, v);
  }
  volumes_.released_count += long(carried_local_.size());
  carried_local_.clear();
  carried_down_.clear();
  carried_id_.clear();
  // The tool's compound keeps its boxes only (the carried spheres follow them).
  Impl& m = *impl_;
  if (m.tool_compound) {
    for (int c = m.tool_compound->getNumChildShapes() - 1; c >= int(m.tool_boxes.size()); --c)
      m.tool_compound->removeChildShapeByIndex(c);
  }
  refreshVolumes();
}

void ParticleSystem::removeParticle(size_t n) {
  btRigidBody* body = particles_[n].body;
  impl_->world->removeRigidBody(body);
  delete body;
  particles_.erase(particles_.begin() + long(n));
}

void ParticleSystem::refreshVolumes() {
  volumes_.count = int(particles_.size());
  volumes_.peak = std::max(volumes_.peak, volumes_.count);
  volumes_.live = particle_volume_ * double(particles_.size());
  // The carried soil from its list, as the live particles from theirs: whole particles.
  volumes_.carried_count = long(carried_local_.size());
  volumes_.carried = particle_volume_ * double(carried_local_.size());
  double pending = merge_carry_;
  for (const auto& [index, v] : reservoir_) pending += v;
  volumes_.pending = pending;
}

// ---- forces ----

std::map<int, double> ParticleSystem::surcharge(const std::vector<SliceRecord>& slices,
                                                double slice_width) const {
  return surchargePerSlice(terrain_contacts_, slices, slice_width, gravity_);
}

Vec3 ParticleSystem::terrainForce() const {
  Vec3 f = Vec3::Zero();
  for (const TerrainContact& c : terrain_contacts_) f += c.force;
  return f;
}

Vec3 ParticleSystem::toolTorque(const Vec3& origin) const {
  Vec3 t = Vec3::Zero();
  for (const auto& [at, f] : tool_contacts_) t += (at - origin).cross(f);
  return t;
}

std::vector<ParticleState> ParticleSystem::particles() const {
  std::vector<ParticleState> out;
  out.reserve(particles_.size());
  for (const Particle& p : particles_) {
    ParticleState s;
    s.id = p.id;
    s.position = fromBullet(eig(p.body->getCenterOfMassPosition()));
    s.velocity = eig(p.body->getLinearVelocity());
    s.rest_time = p.rest_time;
    s.touches_terrain = p.touches_terrain;
    s.touches_tool = p.touches_tool;
    out.push_back(s);
  }
  return out;
}

}  // namespace terracut
