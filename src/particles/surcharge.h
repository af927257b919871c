// Surcharge Q per slice from particle contact forces (SPEC section 6; paper, "Modeling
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
#include "levelset/carve.h"

namespace terracut {

/// One particle-terrain contact point, as the force the particle applies to the terrain.
struct TerrainContact {
  Vec3 point = Vec3::Zero();   ///< contact point on the terrain surface, world [m]
  Vec3 force = Vec3::Zero();   ///< normal + friction force on the terrain, mean over the step [N]
};

/// The wedge footprint of a slice (SPEC section 6): in plan view (projected along gravity),
/// the strip of width slice_width [m] centred on the wedge's surface segment
/// line_a..line_b, from the tool along L. Returns the plan-view distance of `point` from the
/// segment's line [m] when the point's projection falls on the segment and within
/// slice_width / 2 of it, or a negative value when it is outside (or the segment is
/// degenerate in plan view, or the slice is inactive).
double footprintDistance(const SliceRecord& slice, const Vec3& point, double slice_width,
                         const Vec3& up);

/// Q [N/m] per slice index: the component along gravity of the forces of the contacts
/// inside each active slice's footprint, divided by slice_width. A contact inside two
/// footprints (strip edges) counts once, for the slice whose segment is nearest in plan
/// view (the lower index on a tie). Every active slice has an entry (0 without contacts).
/// Stacked particles load the wedge through the bottom layer's terrain contacts, so only
/// terrain contacts are needed. gravity [m/s^2] must be non-zero.
std::map<int, double> surchargePerSlice(const std::vector<TerrainContact>& contacts,
                                        const std::vector<SliceRecord>& slices,
                                        double slice_width, const Vec3& gravity);

/// Removed volume [m^3] of a carve result per slice index, with the cutting model's index
/// convention (SliceRecord::index = floor(s / w_s), s along the width axis w from the tool
/// origin), s taken at each removed vertex's tool-surface point s_t.
/// tool_origin: the tool pose's position (SlicingFrame::origin); width_axis: the cutting
/// model's w (SlicingFrame::width_axis, = u_axis x h_axis of any of its SliceRecords).
std::map<int, double> removedVolumePerSlice(const CarveResult& carve, const Vec3& tool_origin,
                                            const Vec3& width_axis, double slice_width);
/// Same, with w taken from the step's slice records (u_axis x h_axis of the first one), or
/// `fallback_width_axis` when there are none.
std::map<int, double> removedVolumePerSlice(const CarveResult& carve, const Vec3& tool_origin,
                                            const std::vector<SliceRecord>& slices,
                                            const Vec3& fallback_width_axis, double slice_width);

}  // namespace terracut
