// The removed soil as rigid-body particles (docs/model.md section 6; paper, "Modeling Terrain
// Deformations" and "Results and Discussion"): spheres spawned from the volume the tool
// removes, simulated by Bullet against the terrain mesh, the tool and each other; their
// contact forces on the failing wedges give the surcharge Q of the next step's FEE, their
// contacts with the tool are a force on the tool of their own, and particles at rest merge
// back into the level set with their exact volume.
//
// One step of the simulation loop (docs/model.md section 2, step 8), in this order:
//   ps.syncTerrain(mesher);                 // after mesher.update(grid): changed chunks only
//   ps.setTool(tool, state);                // tool pose/velocities at the END of the step
//   ps.deposit(cut.slices, removedVolumePerSlice(carve, ...), grid);   // spawn
//   ps.step(dt, grid);                      // Bullet, contacts, merging, leavers
//   Q = ps.surcharge(cut.slices, w_s);      // feeds CuttingStepInput::surcharge next step
//   ps.toolForce(), ps.toolTorque(origin), ps.volumes()   // logs and the budget
// Merging writes the grid, so the mesher's next update re-meshes those chunks.
//
// Physics choices:
// - Bullet 3 (single precision): btDiscreteDynamicsWorld, btDbvtBroadphase, sequential
//   impulses with two friction directions per contact (so both friction impulses are
//   recorded), gravity from the scene. step(dt) performs `substeps` (default 1) Bullet steps
//   of dt / substeps with maxSubSteps = 0; contact impulses are summed over them, so every
//   reported force is the mean over dt.
// - Friction: Bullet multiplies the two bodies' coefficients, so every body (particles,
//   terrain, tool) gets sqrt(friction): each pair then has `friction`. Rolling friction is
//   combined as r_a mu_b + r_b mu_a: each body gets rolling_friction / (2 sqrt(friction)).
// - Tool: a kinematic body (box and bucket tools: a compound holding a btBoxShape per box of
//   ToolShape::boxes, offset to its centre, since a plate's box is not centred on its origin;
//   mesh tools: a btBvhTriangleMeshShape of ToolShape::triangles). Its world transform is the given pose;
//   Bullet derives a kinematic body's velocity from its previous and current transforms, so
//   the previous transform is set to the pose extrapolated back by (velocity, angular
//   velocity) * dt: the contacts then see exactly the scripted velocities.
// - Terrain: one static btBvhTriangleMeshShape per non-empty mesher chunk; planar chunks are
//   replaced by a fan over their outline, the same surface in far fewer triangles
//   (particles/collision_mesh.h), which cuts the per-sphere narrowphase work.
//
// Volume: one particle holds V_p = 4/3 pi r^3 of soil (no packing correction: the spheres'
// mass density * V_p is the weight of that soil when density = gamma / g, so the surcharge of
// a pile equals the weight of the removed soil it stands for). Invariant, to round-off:
//   deposited = live + pending + merged + lost + carried.
// Removed volume waits per slice index in a reservoir ("pending") until it holds V_p, the
// slice has an active wedge, a free spot exists and fewer than max_count particles live;
// otherwise it stays pending (reported in the particles' volume, never dropped). Merging
// adds exactly V_p by the grid's estimator (particles/merge.h); the float round-off left
// (~1e-11 relative) is carried in `pending`. Particles leaving the grid's box (below its
// min z, outside its x/y extent) are removed and counted as `lost`. A tool with a cavity (a
// bucket: ToolShape::carryRegion) carries the particles it holds at rest (in the cavity,
// touching the tool and not the terrain, slower than rest_speed relative to the tool, for
// rest_time): they leave the world as bodies, stay as spheres of the tool's collision shape
// where they came to rest (so the cavity fills and can overflow), are counted as `carried`,
// and their weight m g stays on the tool (in toolForce(), at their mean tool-local position).
// When the tool has turned, relative to gravity, by more than a sphere's rest angle
// (atan(min(friction, rolling_friction / radius))) since one was carried, the whole load is
// released: live particles again where their spheres were (docs/model.md section 6).
//
// Determinism: particles live in creation order (a released one, with its own id, after the
// live ones, in carried order), Bullet objects are added in that order, chunks in ChunkKey
// order, one thread; the same call sequence gives bit-identical states.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "core/tool_state.h"
#include "core/types.h"
#include "cutting/cutting_model.h"
#include "levelset/sparse_grid.h"
#include "levelset/tool_shape.h"
#include "levelset/volume.h"
#include "mesh/chunked_mesher.h"
#include "mesh/triangle_mesh.h"
#include "particles/surcharge.h"
#include "particles/particle_config.h"

class btRigidBody;

namespace terracut {

/// The particles' side of the volume budget [m^3] and counters.
struct ParticleVolumes {
  double live = 0.0;       ///< V_p times the live particle count [m^3]
  double pending = 0.0;    ///< slice reservoirs + merge round-off carry [m^3]
  double deposited = 0.0;  ///< total given to deposit()/addParticle() [m^3]
  double merged = 0.0;     ///< total merged into the grid, by its estimator [m^3]
  double lost = 0.0;       ///< total removed when leaving the grid [m^3]
  double carried = 0.0;    ///< total at rest in the tool's cavity (a bucket's), carried with it [m^3]
  int count = 0;           ///< live particles
  int peak = 0;            ///< most live particles so far
  long spawned = 0;        ///< particles created so far
  long merged_count = 0;   ///< particles merged so far
  long lost_count = 0;     ///< particles lost so far
  long carried_count = 0;  ///< particles carried now (carried so far minus released; from the carried list)
  long released_count = 0; ///< carried particles given back as live ones so far (the tool turned)
  /// What the budget counts as "particles" (docs/model.md section 6): live + pending [m^3].
  double particles() const { return live + pending; }
};

/// State of one live particle (for rendering and tests).
struct ParticleState {
  uint64_t id = 0;                 ///< creation number, from 0
  Vec3 position = Vec3::Zero();    ///< centre [m]
  Vec3 velocity = Vec3::Zero();    ///< [m/s]
  double rest_time = 0.0;          ///< time spent below rest_speed [s]
  bool touches_terrain = false;    ///< at the last step
  bool touches_tool = false;       ///< at the last step
};

class ParticleSystem {
 public:
  /// `grid` fixes the box outside which particles are lost (min z, x/y extent) and the
  /// estimator used for merging. Throws Error for radius/density <= 0, max_count < 0,
  /// friction < 0, substeps or solver_iterations < 1, spawn_layers < 1.
  ParticleSystem(const ParticleConfig& config, const Vec3& gravity, const SparseGrid& grid,
                 VolumeEstimator estimator);
  ~ParticleSystem();
  ParticleSystem(const ParticleSystem&) = delete;
  ParticleSystem& operator=(const ParticleSystem&) = delete;

  // ---- terrain ----
  /// Replace the collision objects of the chunks the mesher lists in changedChunks() (the
  /// first call takes every chunk).
  void syncTerrain(const ChunkedMesher& mesher);
  /// Set (or with an empty mesh / nullptr remove) one chunk's terrain collision mesh; the
  /// mesh is copied. syncTerrain() is built on it; tests use it directly.
  /// `origin`: what the mesh's positions are relative to (ChunkedMesher::positionOrigin).
  void setTerrainChunk(const ChunkKey& key, const TriangleMesh* mesh, const Vec3& origin);
  size_t terrainChunkCount() const;
  /// Triangles of the terrain collision meshes (after the planar simplification of
  /// particles/collision_mesh.h).
  size_t terrainCollisionTriangles() const;

  // ---- tool ----
  /// The tool's shape and its state at the end of the coming step. The Bullet shape is built
  /// on the first call and rebuilt only when `shape` is another object.
  void setTool(const ToolShape& shape, const ToolState& state);

  // ---- spawning ----
  /// Add removed volume per slice index [m^3] to the reservoirs and spawn what they allow
  /// over the active wedges of `slices` (particles/spawn.h), moving with the slice's wedge
  /// (SliceRecord::wedge_velocity; zero without a tool). Candidates must clear the tool (its SDF >
  /// r + gap), the soil (clearOfSoil) and every particle (centre distance >= 2 r + gap).
  /// Returns the number spawned. Negative volumes throw Error.
  int deposit(const std::vector<SliceRecord>& slices, const std::map<int, double>& removed,
              const SparseGrid& grid);
  /// Create one particle directly (tests, benchmarks); counts V_p as deposited. Returns its
  /// id, or -1 when max_count particles already live (nothing is counted then).
  long addParticle(const Vec3& position, const Vec3& velocity = Vec3::Zero());

  // ---- stepping ----
  /// Advance the world by dt [s] (see the header comment): first release the carried load if
  /// the tool has turned past a sphere's rest angle (live particles again), then step Bullet,
  /// gather the contact forces, remove particles that left the grid (lost), carry those the
  /// tool held at rest (centre in ToolShape::carryRegion, touching the tool and not the
  /// terrain, slower than rest_speed relative to the tool, for rest_time) and merge those that
  /// rested elsewhere: slower than rest_speed for rest_time, touching terrain, not touching the
  /// tool, and the grid can take their volume (mergeSphereVolume with a radius up to 4 r
  /// around the centre).
  void step(double dt, SparseGrid& grid);

  // ---- forces of the last step (means over dt) ----
  /// Q [N/m] per slice index (surchargePerSlice over this step's terrain contacts).
  std::map<int, double> surcharge(const std::vector<SliceRecord>& slices, double slice_width) const;
  const std::vector<TerrainContact>& terrainContacts() const { return terrain_contacts_; }
  Vec3 terrainForce() const;                 ///< total force of particles on the terrain [N]
  /// Force of the particles on the tool, with the carried soil's weight [N].
  Vec3 toolForce() const { return tool_force_; }
  /// Torque of the particle contact forces on the tool about `origin` [N m].
  Vec3 toolTorque(const Vec3& origin) const;

  // ---- state ----
  const ParticleVolumes& volumes() const { return volumes_; }
  int count() const { return int(particles_.size()); }
  std::vector<ParticleState> particles() const;   ///< in the order they live (creation order; released ones after)
  /// Where the carried particles came to rest, in the tool's frame [m], in the order they
  /// were carried (for rendering: they move with the tool).
  const std::vector<Vec3>& carriedLocal() const { return carried_local_; }
  double particleVolume() const { return particle_volume_; }  ///< V_p [m^3]
  /// Mass of the soil the tool carries now [kg]: density x V_p per carried particle.
  double carriedMass() const { return mass_ * double(carried_local_.size()); }
  double radius() const { return config_.radius; }             ///< [m]
  const std::map<int, double>& reservoirs() const { return reservoir_; }  ///< [m^3] per slice

 private:
  struct Impl;
  struct Particle {
    uint64_t id = 0;
    btRigidBody* body = nullptr;   ///< owned by Impl (deleted in removeParticle / ~Impl)
    double rest_time = 0.0;        ///< [s]
    double carry_time = 0.0;       ///< time held at rest in the tool's cavity [s]
    bool touches_terrain = false;
    bool touches_tool = false;
  };
  void gatherContacts(double dt_sub, bool first_substep);
  void removeParticle(size_t n);
  void addCarriedSphere(const Vec3& local);
  /// A Bullet body for particle `id` (a new one's or a released one's), appended to particles_.
  void addBody(uint64_t id, const Vec3& position, const Vec3& velocity);
  /// Gravity's unit direction in the tool's frame at its current pose (zero without gravity).
  Vec3 toolLocalDown() const;
  /// Give back the whole carried load once the tool has turned past a sphere's rest angle
  /// from one particle's carrying (step()).
  void releaseTurned(double dt);
  void refreshVolumes();

  ParticleConfig config_;
  Vec3 gravity_;
  VolumeEstimator estimator_;
  Aabb grid_box_;                    ///< [m]
  // Bullet works in floats (btScalar), whose step is 1 m at 10^7 m: its world is this point,
  // the soil mesh's origin (SparseGrid::floatOrigin, 0 near the world origin), so
  // that a grid far from the world origin keeps their precision. toBullet / fromBullet move a
  // position into and out of that frame (the identity when the origin is 0, to the bit).
  Vec3 bullet_origin_ = Vec3::Zero();
  bool rebased_ = false;
  Vec3 toBullet(const Vec3& p) const { return rebased_ ? Vec3(p - bullet_origin_) : p; }
  Vec3 fromBullet(const Vec3& p) const { return rebased_ ? Vec3(p + bullet_origin_) : p; }
  double particle_volume_;           ///< V_p [m^3]
  double mass_;                      ///< [kg]
  std::unique_ptr<Impl> impl_;
  std::vector<Particle> particles_;  ///< creation order
  uint64_t next_id_ = 0;
  std::map<int, double> reservoir_;  ///< pending volume per slice index [m^3]
  double merge_carry_ = 0.0;         ///< merge round-off not yet in the grid [m^3]
  ParticleVolumes volumes_;
  std::vector<TerrainContact> terrain_contacts_;
  std::vector<std::pair<Vec3, Vec3>> tool_contacts_;  ///< (point, force on tool) [m], [N]
  Vec3 tool_force_ = Vec3::Zero();
  const ToolShape* tool_shape_ = nullptr;
  ToolState tool_state_;
  bool carries_ = false;             ///< the tool has a cavity (ToolShape::carryRegion)
  Aabb carry_region_;                ///< the cavity, tool-local [m]
  std::vector<Vec3> carried_local_;        ///< the carried particles' tool-local centres [m]
  std::vector<uint64_t> carried_id_;       ///< their ids (a released particle keeps its own)
  std::vector<Vec3> carried_down_;         ///< gravity's direction in the tool frame when each was carried
};

}  // namespace terracut
