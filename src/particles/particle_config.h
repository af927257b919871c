// Configuration of the soil particles (keys particles.*, docs/scene_keys.md). The ranges
// are guaranteed by the scene schema; ParticleSystem only asserts them.
#pragma once

namespace terracut {

struct ParticleConfig {
  bool enabled = false;
  double radius = 0.1;                 ///< [m]
  double density = 1800.0;             ///< [kg/m^3]; a scene derives it from soil.gamma / |gravity| when absent (= 1800 for the default soil)
  int max_count = 5000;                ///< most particles alive at once
  double friction = 0.6;               ///< Coulomb coefficient of contacts
  double rest_speed = 0.05;            ///< merge when slower than this [m/s] ...
  double rest_time = 0.5;              ///< ... for this long [s]
  double rolling_friction = 0.02;      ///< rolling resistance lever arm of every contact [m]
  double spawn_gap = 0.01;             ///< clearance of a new particle from tool, soil, others [m]
  int spawn_layers = 4;                ///< layers of spawn spots stacked above a wedge
  int solver_iterations = 10;          ///< Bullet sequential-impulse iterations per step
  int substeps = 1;                    ///< Bullet steps of dt / substeps per simulation step
  double surcharge_tau = 0.1;          ///< time constant of the surcharge filter [s] (0: none)
};

}  // namespace terracut
