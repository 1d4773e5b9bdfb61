#pragma once
/// \file
/// One ball-wall contact as the time-step driver consumes it (StaticWalls, liner::MillLiner).
#include "millwear/core/types.hpp"

#include <cstdint>

namespace mw::geometry {

enum class WallKind : std::uint8_t { shell, end_wall, lifter, static_mesh, plane, mesh };

struct WallContact {
    int slot;        ///< history key, 0 <= slot < n_slots(): an analytic wall, or a mesh's
                     ///< smooth surface and the contact's place on it (SurfaceContact::key),
                     ///< unique in the scene; a contact keeps it while it slides over the surface
    int facet;       ///< global facet index for energy maps, -1 for analytic walls
    TypeId material; ///< wall material index
    WallKind kind;
    Vec3 point;         ///< contact point, lab frame [m]
    Vec3 normal;        ///< unit vector from the ball centre toward the wall, lab frame
    Real overlap;       ///< > 0 [m]
    Vec3 wall_velocity; ///< velocity of the wall material at the contact point, lab frame [m/s]
};

} // namespace mw::geometry
