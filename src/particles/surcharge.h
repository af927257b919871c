// Surcharge Q per slice from particle contact forces (docs/model.md section 6; paper, "Modeling
// Terrain Deformations": "after each simulation step we measure the forces applied by the
// particles to the surface of the soil wedge and feed the resulting surcharge force into the
// FEE formulation"), and the removed volume per slice that feeds the particle spawner.
//
// Pure geometry on plain data (no Bullet): ParticleSystem collects the contacts, these
// functions assign them to the wedge footprints.
#pragma once

#include <map>
#include <vector>

#include "core/types.h"
#include "cutting/cutting_model.h"
#include "cutting/fee.h"
#include "levelset/carve.h"

namespace terracut {

/// One particle-terrain contact point, as the force the particle applies to the terrain.
struct TerrainContact {
  Vec3 point = Vec3::Zero();   ///< contact point on the terrain surface, world [m]
  Vec3 force = Vec3::Zero();   ///< normal + friction force on the terrain, mean over the step [N]
};

/// The wedge footprint of a slice (docs/model.md section 6): in plan view (projected along gravity),
/// the strip of width slice_width [m] centred on the wedge's surface segment
/// line_a..line_b, from the tool along L. Returns the plan-view distance of `point` from the
/// segment's line [m] when the point's projection falls on the segment and within
/// slice_width / 2 of it, or a negative value when it is outside (or the segment is
/// degenerate in plan view, or the slice is inactive).
double footprintDistance(const SliceRecord& slice, const Vec3& point, double slice_width,
                         const Vec3& up);

/// Q [N/m] per slice index: the component along gravity of the forces of the contacts
/// inside each active slice's footprint, divided by the slice's clipped width (its `width`;
/// slice_width for a record without one). The footprint's lateral extent is the clipped strip. A contact inside two
/// footprints (strip edges) counts once, for the slice whose segment is nearest in plan
/// view (the lower index on a tie). Every active slice has an entry (0 without contacts).
/// Stacked particles load the wedge through the bottom layer's terrain contacts, so only
/// terrain contacts are needed. gravity [m/s^2] must be non-zero.
std::map<int, double> surchargePerSlice(const std::vector<TerrainContact>& contacts,
                                        const std::vector<SliceRecord>& slices,
                                        double slice_width, const Vec3& gravity);

// ---- issue 12: the load lying on each slice's slope line (docs/wedge_physics.md) ----------

/// Plan-view frame of a slice's footprint: t along the wedge segment's plan direction from
/// line_a [m], and the signed lateral offset along w (up x that direction) from the slice's
/// mid-plane [m]. The strip is the slice's clipped strip (strip_offset +- width / 2; the full
/// w_s centred on the mid-plane when the record has no width, e.g. hand-made records).
struct FootprintFrame {
  Vec3 origin = Vec3::Zero();  ///< line_a [m]
  Vec3 along = Vec3::Zero();   ///< plan unit vector along L, away from the tool
  Vec3 across = Vec3::Zero();  ///< plan unit vector along w
  double lo = 0.0, hi = 0.0;   ///< lateral extent of the strip [m]
  double width = 0.0;          ///< hi - lo [m]
  bool valid = false;          ///< active slice with a segment longer than 1 micrometre
};
FootprintFrame footprintFrame(const SliceRecord& slice, double slice_width, const Vec3& up);

/// Most bins of a profile: the simulation's bin is one particle radius, at least reach / this
/// (a radius of 1e-9 m asked for 10^9 bins per slice, 8 GB).
inline constexpr double kMaxSurchargeBins = 10000.0;

/// Load profiles along L per active slice index (SurchargeProfile, bins of `bin` [m] up to
/// `reach` [m] from the tool line): the component along gravity of each contact's force,
/// per the strip's width, in the bin of its distance t along L. A contact belongs to the
/// slice whose clipped strip holds it laterally with t in [0, reach] (the nearest strip
/// centre, the lower index on a tie). The wedge of the next FEE solve carries the part that
/// lies within its length l(beta) (cutting/fee.h).
std::map<int, SurchargeProfile> surchargeProfiles(const std::vector<TerrainContact>& contacts,
                                                  const std::vector<SliceRecord>& slices,
                                                  double slice_width, const Vec3& gravity,
                                                  double reach, double bin);

/// Weight per width [N/m] of the particles whose centres lie in each active slice's
/// footprint column (the clipped strip, t in [0, reach]): the bound of that slice's total
/// surcharge (a resting column presses with exactly its weight). `particle_weight` [N].
std::map<int, double> columnWeightPerSlice(const std::vector<Vec3>& centres, double particle_weight,
                                           const std::vector<SliceRecord>& slices,
                                           double slice_width, const Vec3& gravity, double reach);

/// The surcharge filter of issue 12: a first-order exponential average per slice index and
/// bin, f += (1 - exp(-dt / tau)) (x - f), whose unit DC gain conserves the impulse (the sum
/// of f dt equals that of x dt once the input stops and f has decayed); tau = 0 passes the
/// input through. Slices absent from a step's input decay towards 0.
class SurchargeFilter {
 public:
  explicit SurchargeFilter(double tau);
  /// Filter this step's profiles (all with the same bin); returns the filtered profiles of
  /// the indices in `raw`.
  std::map<int, SurchargeProfile> update(const std::map<int, SurchargeProfile>& raw, double dt);

 private:
  double tau_;                              ///< time constant [s]
  std::map<int, std::vector<double>> state_;  ///< filtered load per bin [N/m]
  double bin_ = 0.0;                        ///< [m]
};

/// Raise each bin's load that is below 0 to 0, rebuilding the cumulative profile: the
/// surcharge is the load that loose particles lay on the wedge's surface, and they press on
/// it, they cannot pull it up (docs/wedge_physics.md, "Surcharge filter and bound"). A net
/// upward bin arises where a particle squeezed between the blade and a steep face slides up
/// that face: its friction on the face has an upward part (measured on the dome: up to 6.6 kN
/// from one contact whose normal force was 17.9 kN), and a slice's Q went to -11.9 kN/m, which
/// made Eq. 1 negative and the slice's force 0. Applied after the filter, before the column
/// bound; it only adds load where a bin would pull.
void boundBelowByZero(std::map<int, SurchargeProfile>* profiles);

/// Scale each profile so that its total does not exceed the column weight per width.
void boundByColumnWeight(std::map<int, SurchargeProfile>* profiles,
                         const std::map<int, double>& column_weight);

/// Removed volume [m^3] of a carve result per slice index, with the cutting model's index
/// convention (SliceRecord::index = floor(s / w_s), s along the width axis w from the tool
/// origin), s taken at each removed vertex's tool-surface point s_t.
/// tool_origin: the tool pose's position (SlicingFrame::origin); width_axis: the cutting
/// model's w (SlicingFrame::width_axis, = u_axis x h_axis of any of its SliceRecords).
std::map<int, double> removedVolumePerSlice(const CarveResult& carve, const Vec3& tool_origin,
                                            const Vec3& width_axis, double slice_width);
/// Same, with w taken from the step's slice records (u_axis x h_axis of the first one), or
/// `fallback_width_axis` when there are none. With records, an index outside the step's
/// slices goes to the nearest of them: a tool point on the +w side face (s = +w/2, the
/// frame's end) has index floor(s / w_s) = index_max + 1 when w/2 is a multiple of w_s, a
/// slice the frame does not make (no width), whose reservoir no wedge ever spawned (docs/model.md
/// section 6: removed soil is never dropped).
std::map<int, double> removedVolumePerSlice(const CarveResult& carve, const Vec3& tool_origin,
                                            const std::vector<SliceRecord>& slices,
                                            const Vec3& fallback_width_axis, double slice_width);

}  // namespace terracut
