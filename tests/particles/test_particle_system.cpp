// particles/particle_system.*: Bullet particles on a chunked terrain mesh, contact forces,
// surcharge, spawning, merging, the volume budget and determinism.
#include <doctest/doctest.h>

#include <cmath>

#include "levelset/tool_shape.h"
#include "levelset/volume.h"
#include "particles/particle_system.h"
#include "particle_helpers.h"

using namespace terracut;

namespace {

const Vec3 kGravity(0, 0, -9.81);

struct World {
  std::unique_ptr<SparseGrid> grid;
  ChunkedMesher mesher;
  std::unique_ptr<ParticleSystem> ps;
  double height;
  World(const ParticleConfig& cfg, double h = 0.013, VolumeEstimator e = VolumeEstimator::Centered)
      : height(h) {
    grid = test::flatGrid(Vec3(-1, -1, -0.5), Vec3(2, 1, 0.6), 0.05, h);
    mesher.update(*grid);
    ps = std::make_unique<ParticleSystem>(cfg, kGravity, *grid, e);
    ps->syncTerrain(mesher);
  }
  void run(int steps, double dt = 0.01) {
    for (int s = 0; s < steps; ++s) {
      ps->step(dt, *grid);
      mesher.update(*grid);
      ps->syncTerrain(mesher);
    }
  }
};

ParticleConfig noMerge() {
  ParticleConfig c;
  c.enabled = true;
  c.rest_time = 1e9;  // never merge
  return c;
}

/// deposited - (live + pending + merged + lost + carried): carried is 0 without a bucket.
double budgetError(const ParticleVolumes& v) {
  return std::abs(v.deposited - (v.live + v.pending + v.merged + v.lost + v.carried));
}

}  // namespace

TEST_CASE("particles: one sphere resting on the flat terrain mesh presses with its weight") {
  World w(noMerge());
  REQUIRE(w.ps->terrainChunkCount() > 0);
  const double r = w.ps->radius();
  REQUIRE(w.ps->addParticle(Vec3(0.3, 0.1, w.height + r + 0.002)) == 0);
  w.run(150);
  const double weight = 1800.0 * w.ps->particleVolume() * 9.81;
  const Vec3 f = w.ps->terrainForce();
  CHECK(f.z() == doctest::Approx(-weight).scale(0).epsilon(0.01));
  CHECK(std::abs(f.x()) < 0.01 * weight);
  CHECK(std::abs(f.y()) < 0.01 * weight);
  const auto p = w.ps->particles();
  REQUIRE(p.size() == 1);
  CHECK(p[0].position.z() == doctest::Approx(w.height + r).scale(0).epsilon(0.01));
  CHECK(p[0].touches_terrain);
  CHECK_FALSE(p[0].touches_tool);
  CHECK(w.ps->toolForce().norm() == 0.0);
}

TEST_CASE("particles: surcharge of a resting two-layer pile equals its weight per slice width") {
  World w(noMerge());
  const double r = w.ps->radius(), s = 2 * r + 0.005, z0 = w.height + r + 0.002;
  int n = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j, ++n) w.ps->addParticle(Vec3(0.2 + i * s, (j - 1) * s, z0));
  // Second layer in the four hollows of the first.
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j, ++n)
      w.ps->addParticle(Vec3(0.2 + (i + 0.5) * s, (j - 0.5) * s, z0 + 1.45 * r));
  w.run(300);
  const double weight = n * 1800.0 * w.ps->particleVolume() * 9.81;
  // A slice whose footprint holds every bottom contact, and one beside it that holds none.
  const double ws = 0.7;
  std::vector<SliceRecord> slices = {
      test::sliceAlong(3, Vec3(0.0, 0.0, w.height), Vec3(0.9, 0.0, w.height)),
      test::sliceAlong(4, Vec3(0.0, ws, w.height), Vec3(0.9, ws, w.height)),
  };
  const auto q = w.ps->surcharge(slices, ws);
  REQUIRE(q.count(3) == 1);
  REQUIRE(q.count(4) == 1);
  CHECK(q.at(3) == doctest::Approx(weight / ws).scale(0).epsilon(0.02));
  CHECK(q.at(4) == 0.0);
  for (const ParticleState& p : w.ps->particles()) CHECK(p.position.z() > w.height + 0.95 * r);
}

TEST_CASE("particles: a pile dropped onto the terrain ends above it") {
  World w(noMerge());
  const double r = w.ps->radius();
  // Five loose layers, 180 spheres, dropped from up to 1.1 m above the ground.
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 6; ++i)
        w.ps->addParticle(Vec3(0.1 + 0.21 * i + 0.01 * k, -0.5 + 0.21 * j, w.height + r + 0.05 + 0.25 * k));
  REQUIRE(w.ps->count() == 180);
  double lowest_transient = 1e9;
  for (int s = 0; s < 60; ++s) {
    w.run(5);
    for (const ParticleState& p : w.ps->particles())
      lowest_transient = std::min(lowest_transient, p.position.z() - w.height);
  }
  double lowest = 1e9;
  for (const ParticleState& p : w.ps->particles()) lowest = std::min(lowest, p.position.z() - w.height);
  MESSAGE("pile: lowest centre above the surface at the end " << lowest / r << " r, during the fall "
          << lowest_transient / r << " r; lost " << w.ps->volumes().lost_count);
  // The bound of docs/model.md section 6 is "never more than its radius below the surface" (centre above the
  // surface); at rest they are within 5 % of resting contact.
  CHECK(lowest_transient > 0.0);
  CHECK(lowest > 0.95 * r);
  CHECK(budgetError(w.ps->volumes()) <= 1e-12 * w.ps->volumes().deposited);
}

TEST_CASE("particles: rolling friction stops a rolling sphere") {
  World w(noMerge());
  const double r = w.ps->radius();
  w.ps->addParticle(Vec3(0.0, 0.0, w.height + r + 0.001), Vec3(1.0, 0, 0));
  double stop_t = -1;
  for (int s = 0; s < 300; ++s) {
    w.run(1);
    if (stop_t < 0 && w.ps->particles()[0].velocity.norm() < 0.01) stop_t = (s + 1) * 0.01;
  }
  MESSAGE("rolling: stopped at t = " << stop_t << " s, x = " << w.ps->particles()[0].position.x());
  // Analytic for a resisting torque mu_r N (mu_r = 0.02 m): ~0.05 s of slip, then
  // a = -mu_r g / (1.4 r) = -1.4 m/s^2 from 5/7 m/s: stops near t = 0.56 s after ~0.22 m.
  // Bullet's rolling-friction constraint acts on the angular velocity directly, so allow
  // 40 %; without it the sphere would roll on for the whole 3 s.
  CHECK(stop_t > 0.3);
  CHECK(stop_t < 0.8);
  CHECK(w.ps->particles()[0].position.x() > 0.13);
  CHECK(w.ps->particles()[0].position.x() < 0.31);
}

TEST_CASE("particles: the same call sequence gives bit-identical states") {
  auto simulate = [] {
    World w(noMerge());
    std::vector<Vec3> out;
    for (int s = 0; s < 60; ++s) {
      if (s % 3 == 0) w.ps->addParticle(Vec3(0.3 + 0.01 * s, 0.02 * (s % 7), w.height + 0.5));
      w.run(1);
    }
    for (const ParticleState& p : w.ps->particles()) {
      out.push_back(p.position);
      out.push_back(p.velocity);
    }
    out.push_back(w.ps->terrainForce());
    return out;
  };
  const auto a = simulate();
  const auto b = simulate();
  REQUIRE(a.size() == b.size());
  for (size_t n = 0; n < a.size(); ++n)
    for (int c = 0; c < 3; ++c) CHECK(a[n][c] == b[n][c]);
}

TEST_CASE("particles: resting particles merge back with their exact volume (both estimators)") {
  for (VolumeEstimator e : {VolumeEstimator::Centered, VolumeEstimator::Paper}) {
    ParticleConfig cfg;
    cfg.enabled = true;
    cfg.rest_time = 0.3;
    World w(cfg, 0.013, e);
    const double v0 = totalVolume(*w.grid, e);
    const double r = w.ps->radius();
    for (int i = 0; i < 4; ++i) w.ps->addParticle(Vec3(0.2 + 0.3 * i, 0.0, w.height + r + 0.002));
    w.run(150);
    const ParticleVolumes& v = w.ps->volumes();
    CHECK(v.merged_count == 4);
    CHECK(v.count == 0);
    const double vp = w.ps->particleVolume();
    CHECK(std::abs(v.merged - 4 * vp) <= 1e-10 * 4 * vp);
    CHECK(std::abs(v.merged + v.pending - 4 * vp) <= 1e-15);  // the round-off is carried
    const double grown = totalVolume(*w.grid, e) - v0;
    CHECK(std::abs(grown - 4 * vp) <= 1e-9 * 4 * vp);
    CHECK(budgetError(v) <= 1e-15);
  }
}

TEST_CASE("particles: deposit spawns over the wedge, clear of tool, soil and each other") {
  ParticleConfig cfg = noMerge();
  World w(cfg);
  auto tool = makePlateTool(1.0, 0.8, 0.05);
  ToolState ts;
  // A vertical blade facing +x at x = 0, its edge 0.1 below the surface.
  ts.pose.position = Vec3(0.0, 0.0, w.height - 0.1);
  ts.pose.rotation = toolFrame(Vec3(1, 0, 0), Vec3(0, 1, 0));
  ts.velocity = Vec3(0.5, 0, 0);
  w.ps->setTool(*tool, ts);
  const double vp = w.ps->particleVolume();
  std::vector<SliceRecord> slices;
  std::map<int, double> removed;
  for (int k = -2; k < 2; ++k) {
    const double y = (k + 0.5) * 0.2;
    slices.push_back(test::sliceAlong(k, Vec3(0.0, y, w.height), Vec3(0.3, y, w.height)));
    // The wedge's velocity (Eq. 3's v_w = a i_w; issue 12: particles move with the wedge,
    // not with the tool's 0.5 m/s).
    slices.back().wedge_velocity = Vec3(0.4, 0.0, 0.2);
    removed[k] = 3.5 * vp;
  }
  slices[3].active = false;  // this slice keeps its volume
  const int spawned = w.ps->deposit(slices, removed, *w.grid);
  CHECK(spawned == 9);
  CHECK(w.ps->reservoirs().at(1) == doctest::Approx(3.5 * vp).scale(0));
  CHECK(w.ps->reservoirs().at(-2) == doctest::Approx(0.5 * vp).scale(0));
  const auto ps = w.ps->particles();
  const double r = w.ps->radius();
  for (size_t a = 0; a < ps.size(); ++a) {
    CHECK(ps[a].position.z() >= w.height + r + cfg.spawn_gap - 1e-9);
    CHECK(tool->sdf(ts.pose.toLocal(ps[a].position), nullptr) > r);
    CHECK((ps[a].velocity - Vec3(0.4, 0.0, 0.2)).norm() < 1e-6);
    for (size_t b = a + 1; b < ps.size(); ++b) CHECK((ps[a].position - ps[b].position).norm() >= 2 * r);
  }
  CHECK(budgetError(w.ps->volumes()) <= 1e-15);
  CHECK(w.ps->volumes().particles() == doctest::Approx(4 * 3.5 * vp).scale(0));
}

TEST_CASE("particles: max_count keeps the rest of the volume pending") {
  ParticleConfig cfg = noMerge();
  cfg.max_count = 5;
  World w(cfg);
  const double vp = w.ps->particleVolume();
  std::vector<SliceRecord> slices = {test::sliceAlong(0, Vec3(0.0, 0.0, w.height), Vec3(1.5, 0.0, w.height))};
  w.ps->deposit(slices, {{0, 10.25 * vp}}, *w.grid);
  CHECK(w.ps->count() == 5);
  CHECK(w.ps->addParticle(Vec3(0, 0, 1)) == -1);
  const ParticleVolumes& v = w.ps->volumes();
  CHECK(v.live == doctest::Approx(5 * vp).scale(0));
  CHECK(v.pending == doctest::Approx(5.25 * vp).scale(0));
  CHECK(v.particles() == doctest::Approx(10.25 * vp).scale(0));
  CHECK(budgetError(v) <= 1e-15);
}

TEST_CASE("particles: a particle falling off the grid is counted as lost") {
  World w(noMerge());
  w.ps->addParticle(Vec3(-1.3, 0.0, 0.3));  // outside the grid's x extent, above nothing
  w.ps->addParticle(Vec3(0.5, 0.0, w.height + 0.2));
  w.run(5);
  const ParticleVolumes& v = w.ps->volumes();
  CHECK(v.lost_count == 1);
  CHECK(v.lost == doctest::Approx(w.ps->particleVolume()).scale(0));
  CHECK(v.count == 1);
  CHECK(budgetError(v) <= 1e-15);
}

TEST_CASE("particles: a blade pushing a row of particles feels them, and they move with it") {
  World w(noMerge());
  auto tool = makePlateTool(1.0, 0.6, 0.05);
  ToolState ts;
  ts.pose.rotation = toolFrame(Vec3(1, 0, 0), Vec3(0, 1, 0));
  ts.velocity = Vec3(0.5, 0, 0);
  const double r = w.ps->radius();
  for (int j = -2; j <= 2; ++j) w.ps->addParticle(Vec3(0.3, 0.21 * j, w.height + r + 0.002));
  double fx_min = 0.0;
  for (int s = 0; s < 100; ++s) {
    const double t = (s + 1) * 0.01;
    ts.pose.position = Vec3(-0.2 + 0.5 * t, 0.0, w.height + 0.01);
    w.ps->setTool(*tool, ts);
    w.run(1);
    fx_min = std::min(fx_min, w.ps->toolForce().x());
  }
  // The particles resist the blade (force on the tool along -x), and they were pushed ahead.
  CHECK(fx_min < 0.0);
  // The blade's face ends at x = 0.3: the particles sit just ahead of it, moving with it.
  for (const ParticleState& p : w.ps->particles()) {
    CHECK(p.position.x() > 0.3 + r - 0.01);
    CHECK(p.velocity.x() == doctest::Approx(0.5).scale(0).epsilon(0.05));
  }
}

TEST_CASE("particles: a resting pile gives Q within 2% of its weight through the profile, filter and bound (issue 12)") {
  World w(noMerge());
  const double r = w.ps->radius(), s = 2 * r + 0.005, z0 = w.height + r + 0.002;
  int n = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j, ++n) w.ps->addParticle(Vec3(0.2 + i * s, (j - 1) * s, z0));
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j, ++n)
      w.ps->addParticle(Vec3(0.2 + (i + 0.5) * s, (j - 0.5) * s, z0 + 1.45 * r));
  const double ws = 0.7, reach = 1.5;
  const double w_particle = 1800.0 * w.ps->particleVolume() * 9.81;
  const double weight = n * w_particle;
  std::vector<SliceRecord> slices = {test::sliceAlong(3, Vec3(0.0, 0.0, w.height), Vec3(0.9, 0.0, w.height))};
  SurchargeFilter filter(0.1);
  std::map<int, SurchargeProfile> q;
  double max_ratio = 0.0;
  for (int step = 0; step < 300; ++step) {
    w.run(1);
    q = filter.update(surchargeProfiles(w.ps->terrainContacts(), slices, ws, kGravity, reach, r), 0.01);
    std::vector<Vec3> centres;
    for (const ParticleState& p : w.ps->particles()) centres.push_back(p.position);
    boundByColumnWeight(&q, columnWeightPerSlice(centres, w_particle, slices, ws, kGravity, reach));
    max_ratio = std::max(max_ratio, q.at(3).total() * ws / weight);
  }
  MESSAGE("resting pile: Q w_s / weight = " << q.at(3).total() * ws / weight << ", max over the settling "
          << max_ratio);
  CHECK(q.at(3).total() * ws == doctest::Approx(weight).scale(0).epsilon(0.02));
  CHECK(max_ratio <= 1.0 + 1e-12);  // the column bound holds in every step
}

namespace {
/// Particles on, merging or carried after `rest_time` [s] at rest.
ParticleConfig restingAfter(double rest_time) {
  ParticleConfig c;
  c.enabled = true;
  c.rest_time = rest_time;
  return c;
}

/// A still bucket with its origin at `position` and its cavity open along `normal` (its width
/// along world x), set as the world's tool; returns its state.
ToolState holdBucket(World& w, const ToolShape& bucket, const Vec3& position, const Vec3& normal) {
  ToolState ts;
  ts.pose.position = position;
  ts.pose.rotation = toolFrame(normal, Vec3(1, 0, 0));
  w.ps->setTool(bucket, ts);
  return ts;
}
}  // namespace

TEST_CASE("particles: at rest in a bucket's cavity they are carried, with their exact volume and weight, beside it they merge") {
  // A bucket held above the ground with its cavity open upwards (tool frame = world frame):
  // the cavity is x in [-0.25, 0.65], y in [-0.3, 0.45], z in [0.3, 0.8].
  const ParticleConfig cfg = restingAfter(0.3);
  World w(cfg);
  auto bucket = makeBucketTool(1.0, 0.8, 0.5, 0.05);
  const ToolState ts = holdBucket(w, *bucket, Vec3(0.2, -0.3, 0.3), Vec3(0, 0, 1));
  REQUIRE((ts.pose.toWorld(Vec3(0, 1, 0)) - ts.pose.position - Vec3(0, 1, 0)).norm() < 1e-12);
  const double r = w.ps->radius();
  for (int i = 0; i < 3; ++i) w.ps->addParticle(Vec3(0.0 + 0.2 * i, 0.05, 0.3 + r + 0.01));
  w.ps->addParticle(Vec3(1.2, 0.0, w.height + r + 0.002));  // on the ground beside the bucket
  w.run(100);
  const ParticleVolumes& v = w.ps->volumes();
  CHECK(v.carried_count == 3);
  CHECK(v.merged_count == 1);
  CHECK(v.count == 0);
  const double vp = w.ps->particleVolume();
  CHECK(v.carried == 3 * vp);  // whole particles, no estimator involved
  CHECK(budgetError(v) <= 1e-15);
  // Nothing touches the bucket any more: the force on it is the carried soil's weight alone,
  // acting at the carried particles' mean centre (x = 0.2, y = 0.05 in the world).
  const double m = 1800.0 * vp;
  CHECK((w.ps->toolForce() - 3 * m * kGravity).norm() <= 1e-9 * 3 * m * 9.81);
  const Vec3 torque = w.ps->toolTorque(ts.pose.position);
  CHECK(torque.x() == doctest::Approx(0.35 * 3 * m * -9.81).scale(0).epsilon(1e-3));  // (y - y0) F_z
  CHECK(std::abs(torque.y()) < 1e-3);  // -(x - x0) F_z, the mean x is the bucket's x0 [N m]
  CHECK(std::abs(torque.z()) < 1e-9);
}

TEST_CASE("particles: a bucket moving at constant speed carries the particles resting in it (at rest relative to it)") {
  const ParticleConfig cfg = restingAfter(0.3);
  auto bucket = makeBucketTool(1.0, 0.8, 0.5, 0.05);
  auto plate = makePlateTool(1.0, 0.8, 0.05);
  const Vec3 velocity(0.5, 0, 0);
  for (const bool carries : {true, false}) {
    World world(cfg);
    const double r = world.ps->radius();
    ToolState ts;
    ts.pose.rotation = toolFrame(Vec3(0, 0, 1), Vec3(1, 0, 0));
    ts.velocity = velocity;
    // The cavity starts at x in [-0.65, 0.25] and ends 0.4 m further on.
    for (int i = 0; i < 2; ++i) world.ps->addParticle(Vec3(-0.4 + 0.3 * i, 0.05, 0.3 + r + 0.01), velocity);
    for (int s = 0; s < 80; ++s) {
      ts.pose.position = Vec3(-0.2, -0.3, 0.3) + velocity * (s + 1) * 0.01;
      world.ps->setTool(carries ? *bucket : *plate, ts);
      world.run(1);
    }
    const ParticleVolumes& v = world.ps->volumes();
    CAPTURE(carries);
    CHECK(budgetError(v) <= 1e-15);
    if (carries) {
      CHECK(v.carried_count == 2);
      CHECK(v.count == 0);
    } else {
      // On the plate (the bucket's floor alone) they ride along at 0.5 m/s: never at rest
      // in the world, no cavity to be carried in.
      CHECK(v.carried_count == 0);
      CHECK(v.count == 2);
      for (const ParticleState& p : world.ps->particles()) CHECK(p.velocity.x() == doctest::Approx(0.5).scale(0).epsilon(0.05));
    }
  }
}

TEST_CASE("particles: a bucket carries only what it holds: its cavity fills and overflows, a particle it does not touch stays out") {
  const ParticleConfig cfg = restingAfter(0.2);
  {
    // 40 particles dropped one by one, every 0.1 s, over a still bucket whose cavity is
    // 0.4 x 0.45 x 0.3 m (0.054 m^3; a 0.2 m sphere's cube is 0.008 m^3, so at most 6 whole
    // cubes fit): the carried ones stay as spheres of the bucket, so the cavity fills, and
    // what comes later rests on the pile or spills over the walls.
    World w(cfg);
    auto bucket = makeBucketTool(0.5, 0.5, 0.3, 0.05);
    holdBucket(w, *bucket, Vec3(0.5, -0.2, 0.2), Vec3(0, 0, 1));
    const double r = w.ps->radius();
    for (int n = 0; n < 40; ++n) {
      w.ps->addParticle(Vec3(0.5 + 0.01 * (n % 3), 0.03 + 0.01 * (n % 2), 0.2 + 0.3 + 2.5 * r));
      w.run(10);
    }
    w.run(150);
    const ParticleVolumes& v = w.ps->volumes();
    MESSAGE("carried " << v.carried_count << ", merged " << v.merged_count << ", lost " << v.lost_count << ", live " << v.count);
    CHECK(v.carried_count >= 2);
    CHECK(v.carried <= 0.4 * 0.45 * 0.3);  // never more than the cavity holds
    CHECK(v.carried_count + v.merged_count + v.lost_count + v.count == 40);
    CHECK(v.merged_count + v.lost_count + v.count > 0);  // the rest spilled or lies on the pile
    CHECK(budgetError(v) <= 1e-15);
  }
  {
    // A bucket upside down just above the ground: a particle resting on the ground lies in
    // its cavity's box but touches the terrain, not the bucket. It merges into the terrain.
    World w(cfg);
    auto bucket = makeBucketTool(1.0, 0.8, 0.5, 0.05);
    // Its +y (up the floor) is world -y.
    const ToolState ts = holdBucket(w, *bucket, Vec3(0.2, 0.3, w.height + 0.55), Vec3(0, 0, -1));
    const double r = w.ps->radius();
    Aabb cavity;
    REQUIRE(bucket->carryRegion(&cavity));
    const Vec3 c(0.2, 0.1, w.height + r + 0.002);
    const Vec3 local = ts.pose.toLocal(c);
    REQUIRE(((local.array() > cavity.lo.array()).all() && (local.array() < cavity.hi.array()).all()));
    w.ps->addParticle(c);
    w.run(60);
    CHECK(w.ps->volumes().carried_count == 0);
    CHECK(w.ps->volumes().merged_count == 1);
  }
  {
    // With rest_time 0, a particle thrown through a still bucket's cavity at 5 m/s without
    // touching it is not carried.
    World w(restingAfter(0.0));
    auto bucket = makeBucketTool(1.0, 0.8, 0.5, 0.05);
    holdBucket(w, *bucket, Vec3(0.2, -0.3, 0.3), Vec3(0, 0, 1));
    w.ps->addParticle(Vec3(0.2, 0.05, 0.6), Vec3(0, 0, 5.0));
    w.run(1);
    CHECK(w.ps->volumes().carried_count == 0);
    CHECK(w.ps->count() == 1);
  }
}

namespace {
/// A still bucket 0.9 m up with its cavity open upwards (tool frame = world frame) that has
/// carried three particles resting on its floor; returns its state.
ToolState bucketCarryingThree(World& w, const ToolShape& bucket) {
  const ToolState ts = holdBucket(w, bucket, Vec3(0.2, -0.3, 0.9), Vec3(0, 0, 1));
  const double r = w.ps->radius();
  for (int i = 0; i < 3; ++i) w.ps->addParticle(Vec3(0.0 + 0.2 * i, 0.05, 0.9 + r + 0.01));
  w.run(100);
  REQUIRE(w.ps->volumes().carried_count == 3);
  return ts;
}
}  // namespace

TEST_CASE("particles: a bucket turned past a sphere's rest angle gives its carried soil back, and turned over it spills it") {
  // A still bucket carrying three particles (bucketCarryingThree) turns about its width axis
  // (world x, through its lip) at 90 deg/s, lip down. A carried particle is released once
  // gravity has turned in the tool frame by more than a sphere's rest angle,
  // atan(min(friction, rolling_friction / radius)) = atan(min(0.6, 0.02 / 0.1)) = 11.31 deg:
  // at 0.9 deg per step, in turning step 13 (11.7 deg), not in step 12 (10.8 deg).
  const ParticleConfig cfg = restingAfter(0.3);
  REQUIRE(cfg.friction == 0.6);
  REQUIRE(cfg.rolling_friction == 0.02);
  REQUIRE(cfg.radius == 0.1);
  World w(cfg);
  auto bucket = makeBucketTool(1.0, 0.8, 0.5, 0.05);
  ToolState ts = bucketCarryingThree(w, *bucket);
  const ParticleVolumes& v = w.ps->volumes();
  const Quat start = ts.pose.rotation;
  const double rate = 0.5 * std::numbers::pi;  // [rad/s]
  ts.angular_velocity = Vec3(rate, 0, 0);
  int released_at = -1;
  for (int s = 1; s <= 200; ++s) {
    const double angle = rate * 0.01 * s;
    ts.pose.rotation = Quat(Eigen::AngleAxisd(angle, Vec3::UnitX())) * start;
    if (s == 200) ts.angular_velocity = Vec3::Zero();
    w.ps->setTool(*bucket, ts);
    w.run(1);
    if (released_at < 0 && v.released_count > 0) released_at = s;
    if (s == 12) {
      // 10.8 deg: still carried.
      CHECK(v.carried_count == 3);
      CHECK(w.ps->carriedLocal().size() == 3);
    }
    CHECK(budgetError(v) <= 1e-15);
  }
  CHECK(released_at == 13);
  w.run(200);  // upside down, still: what fell out lands and merges
  MESSAGE("after the turn: carried " << v.carried_count << ", released " << v.released_count << ", merged "
                                     << v.merged_count << ", lost " << v.lost_count << ", live " << v.count);
  CHECK(v.released_count == 3);
  CHECK(v.carried_count == 0);
  CHECK(v.carried == 0.0);
  CHECK(w.ps->carriedLocal().empty());
  // Rolled out over the lip and fell 0.9 m: on the ground (merged or still rolling) or rolled
  // off the grid's side (lost).
  CHECK(v.merged_count + v.count + v.lost_count == 3);
  CHECK(v.merged_count >= 1);
  for (const ParticleState& p : w.ps->particles()) CHECK(p.position.z() < 0.4);  // below the upturned walls
  CHECK(budgetError(v) <= 1e-15);
  // Nothing left in or on the bucket: no weight on it.
  CHECK(w.ps->toolForce().norm() < 1e-9);
}

TEST_CASE("particles: carried soil stays carried while the bucket turns by less than a sphere's rest angle") {
  const ParticleConfig cfg = restingAfter(0.3);
  World w(cfg);
  auto bucket = makeBucketTool(1.0, 0.8, 0.5, 0.05);
  ToolState ts = bucketCarryingThree(w, *bucket);
  // 8 deg lip down over 0.25 s, then held for 0.5 s; and 8 deg back, lip up (the rest angle
  // is 11.31 deg).
  const Quat start = ts.pose.rotation;
  for (const double sign : {1.0, -1.0}) {
    const double rate = sign * 8.0 / 0.25 * std::numbers::pi / 180.0;  // [rad/s]
    for (int s = 1; s <= 75; ++s) {
      ts.angular_velocity = s <= 25 ? Vec3(rate, 0, 0) : Vec3::Zero();
      ts.pose.rotation = Quat(Eigen::AngleAxisd(rate * 0.01 * std::min(s, 25), Vec3::UnitX())) * start;
      w.ps->setTool(*bucket, ts);
      w.run(1);
    }
    CAPTURE(sign);
    CHECK(w.ps->volumes().carried_count == 3);
    CHECK(w.ps->volumes().released_count == 0);
    const double m = 1800.0 * w.ps->particleVolume();
    CHECK((w.ps->toolForce() - 3 * m * kGravity).norm() <= 1e-9 * 3 * m * 9.81);
  }
}


TEST_CASE("particles: the rest angle of the release is Bullet's own: a sphere rests on a floor tilted less, rolls off one tilted more") {
  // One particle set down 0.4 m up the floor of a still bucket tilted lip down by theta. The
  // release rule takes atan(min(friction, rolling_friction / radius)) = 11.31 deg as the
  // steepest face a sphere rests on; Bullet's contacts must agree: at 9 deg it comes to rest
  // and is carried, at 14 deg it rolls out over the lip and is not. (Measured: it rests up to
  // 11.6 deg and rolls from 12 deg; the 0.3 s rest test accepts the slow start just above
  // the limit.)
  for (const double deg : {9.0, 14.0}) {
    World w(restingAfter(0.3));
    auto bucket = makeBucketTool(1.0, 0.8, 0.5, 0.05);
    const double th = deg * std::numbers::pi / 180.0;
    const ToolState ts = holdBucket(w, *bucket, Vec3(0.2, -0.3, 0.9), Vec3(0, -std::sin(th), std::cos(th)));
    w.ps->addParticle(ts.pose.toWorld(Vec3(0.0, 0.4, w.ps->radius() + 0.002)));
    w.run(150);
    CAPTURE(deg);
    CHECK(w.ps->volumes().carried_count == (deg < 11.31 ? 1 : 0));
  }
}

TEST_CASE("particles: the carried load is released as a whole, and what stays at rest in the bucket is carried again") {
  // Particle A is carried in a level bucket; the bucket tilts lip up (its far end down) by
  // 8 deg, and particle B, dropped in then, is carried at that tilt. Tilting on to 15 deg
  // turns gravity 15 deg from A's carrying (past the 11.31 deg rest angle) and 7 deg from B's:
  // both are released in the same step, since the carried particles hold each other up.
  // Rolled against the back wall, both come to rest there and are carried again.
  World w(restingAfter(0.3));
  auto bucket = makeBucketTool(1.0, 0.8, 0.5, 0.05);
  ToolState ts = holdBucket(w, *bucket, Vec3(0.2, -0.3, 0.9), Vec3(0, 0, 1));
  const double r = w.ps->radius();
  w.ps->addParticle(ts.pose.toWorld(Vec3(-0.2, 0.3, r + 0.002)));
  w.run(60);
  const ParticleVolumes& v = w.ps->volumes();
  REQUIRE(v.carried_count == 1);
  const Quat level = ts.pose.rotation;
  auto tilt = [&](double deg) {  // lip up: the floor turned about -x, its far end (+y) down
    ts.pose.rotation = Quat(Eigen::AngleAxisd(-deg * std::numbers::pi / 180.0, Vec3::UnitX())) * level;
    w.ps->setTool(*bucket, ts);
  };
  tilt(8.0);
  w.run(1);
  REQUIRE(v.carried_count == 1);
  REQUIRE(v.released_count == 0);
  w.ps->addParticle(ts.pose.toWorld(Vec3(0.2, 0.3, r + 0.002)));
  w.run(60);
  REQUIRE(v.carried_count == 2);
  tilt(15.0);
  w.run(1);
  CHECK(v.released_count == 2);
  CHECK(v.carried_count == 0);
  CHECK(w.ps->carriedLocal().empty());
  CHECK(w.ps->count() == 2);
  CHECK(budgetError(v) <= 1e-15);
  w.run(250);
  MESSAGE("after re-settling: carried " << v.carried_count << ", live " << v.count << ", merged " << v.merged_count);
  CHECK(v.carried_count == 2);
  CHECK(v.released_count == 2);
  // Against the back wall: its inner face is at y = length - thickness = 0.75.
  for (const Vec3& local : w.ps->carriedLocal()) CHECK(local.y() == doctest::Approx(0.75 - r).scale(0).epsilon(0.005 / 0.65));
  CHECK(budgetError(v) <= 1e-15);
}
