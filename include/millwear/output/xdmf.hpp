#pragma once
/// \file
/// XDMF 3 description of a result file, so that ParaView opens the balls and the lifter surface
/// (docs/output.md). The XDMF file only points into the HDF5 file; it holds no data itself.
#include "millwear/output/h5file.hpp"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace mw::output {

/// One frame of the wear series: the lifter of /wear/step_NNN (docs/output.md "/wear").
struct WearFrame {
    std::int64_t step = 0;        ///< NNN: the profile before wear step NNN (after the last: K)
    double time = 0;              ///< h of service of that profile, or NNN without real time
    std::int64_t n_vertices = 0;  ///< rows of /wear/step_NNN/mesh/vertices [V, 3]
    std::int64_t n_triangles = 0; ///< rows of /wear/step_NNN/mesh/triangles [F, 3]
    bool impact_energy_per_area = false;   ///< /wear/step_NNN/facets/impact_energy_per_area [F]
    bool abrasion_energy_per_area = false; ///< /wear/step_NNN/facets/abrasion_energy_per_area [F]
    bool height_loss = false;              ///< /wear/step_NNN/facets/height_loss [F] (m)
};

/// What the HDF5 file holds (shapes), as xdmf_content() finds it.
struct XdmfContent {
    double time = 0;               ///< s, the time of /particles/final (Time element)
    std::int64_t n_particles = 0;  ///< rows of /particles/final/position [N, 3]; 0 = no balls
    bool radius = false;           ///< /particles/final/radius [N]
    bool velocity = false;         ///< /particles/final/velocity [N, 3]
    bool angular_velocity = false; ///< /particles/final/angular_velocity [N, 3]
    bool id = false;               ///< /particles/final/id [N] (int64)
    bool id_is_row = false;        ///< id[k] == k for all k: used as the Polyvertex connectivity
    std::int64_t n_vertices = 0;   ///< rows of /mesh/vertices [V, 3]; 0 = no mesh
    std::int64_t n_triangles = 0;  ///< rows of /mesh/triangles [F, 3] (int64 vertex indices)
    bool impact_energy = false;    ///< /facets/impact_energy [F]
    bool abrasion_energy = false;  ///< /facets/abrasion_energy [F]
    bool impact_energy_per_area = false;   ///< /facets/impact_energy_per_area [F] (J/m^2)
    bool abrasion_energy_per_area = false; ///< /facets/abrasion_energy_per_area [F] (J/m^2)
    /// /particles/trajectory/time [T] (s), when /particles/trajectory/position is [T, N, 3]
    std::vector<double> frame_times;
    bool frame_velocity = false;         ///< /particles/trajectory/velocity [T, N, 3]
    bool frame_angular_velocity = false; ///< /particles/trajectory/angular_velocity [T, N, 3]
    /// /wear/step_NNN/mesh, NNN = 0, 1, ... while present; times in hours of service when every
    /// frame has a finite /wear/step_NNN/mesh attribute `service_hours`, else the step index
    std::vector<WearFrame> wear_frames;
    bool wear_time_is_hours = false;
};

/// Collective: reads the shapes of the datasets above from an open file (written or committed).
/// Datasets of the wrong shape are left out (e.g. facet energies whose length is not F).
XdmfContent xdmf_content(const H5File& file);

/// XDMF 3 file next to an HDF5 result: the balls (Polyvertex, attributes radius, velocity,
/// angular_velocity, id) from /particles/final and, if present, the lifter surface (Triangle
/// topology) from /mesh/vertices and /mesh/triangles with per-facet cell attributes
/// /facets/impact_energy_per_area and abrasion_energy_per_area (J/m^2; the first, so that
/// ParaView colours the lifters by the impact energy per m^2 when the file is opened), then
/// /facets/impact_energy and abrasion_energy (J). The HDF5 file is referred to relative to
/// the XDMF file's folder. Written atomically (tmp + rename). Not collective: call on one rank.
/// Throws mw::RunFailure if the file cannot be written.
void write_xdmf(const std::filesystem::path& xdmf, const std::filesystem::path& h5,
                const XdmfContent& content);

/// The XDMF text write_xdmf() writes (`h5_ref` is the file name used in the DataItems).
std::string xdmf_text(const std::string& h5_ref, const XdmfContent& content);

/// XDMF 3 temporal collection of the trajectory frames (/particles/trajectory/position [T, N, 3]
/// and velocity, angular_velocity when present, one HyperSlab per frame; radius and id from
/// /particles/final when they have N rows), so ParaView plays the balls as an animation.
/// Atomic, not collective, like write_xdmf(); RunFailure if content has no frames.
void write_xdmf_trajectory(const std::filesystem::path& xdmf, const std::filesystem::path& h5,
                           const XdmfContent& content);
std::string xdmf_trajectory_text(const std::string& h5_ref, const XdmfContent& content);

/// XDMF 3 temporal collection of the worn lifter, one grid per wear frame (content.wear_frames):
/// Triangle topology /wear/step_NNN/mesh/triangles, geometry /wear/step_NNN/mesh/vertices, cell
/// attributes impact_energy_per_area (first: ParaView colours by it), abrasion_energy_per_area
/// (J/m^2) and height_loss (m) from /wear/step_NNN/facets, those present; Time = the frame's
/// time. Atomic, not collective, like write_xdmf(); RunFailure if content has no wear frames.
void write_xdmf_wear(const std::filesystem::path& xdmf, const std::filesystem::path& h5,
                     const XdmfContent& content);
std::string xdmf_wear_text(const std::string& h5_ref, const XdmfContent& content);
/// OUT.wear.xdmf for the result OUT.h5 (the extension replaced).
std::filesystem::path wear_xdmf_path(const std::filesystem::path& h5);

} // namespace mw::output
