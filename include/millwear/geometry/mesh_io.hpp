#pragma once
/// \file
/// STL (ascii and binary) and OFF readers and writers. Readers throw mw::InputError naming the
/// file, the record ("facet 12", "vertex 3", "header") and the line (ascii formats) on bad input.
/// STL vertices with bit-identical coordinates are merged, so facets share edges and vertices.
#include "millwear/geometry/surface_mesh.hpp"

#include <string>

namespace mw::geometry {

/// Reads `path` by its extension (.stl / .off, case-insensitive); STL binary or ascii is detected
/// from the content (binary: size = 84 + 50 n bytes).
SurfaceMesh read_mesh(const std::string& path);
SurfaceMesh read_stl(const std::string& path);
SurfaceMesh read_off(const std::string& path);

void write_stl_ascii(const SurfaceMesh& mesh, const std::string& path,
                     const std::string& name = "millwear");
void write_stl_binary(const SurfaceMesh& mesh, const std::string& path);
void write_off(const SurfaceMesh& mesh, const std::string& path);

} // namespace mw::geometry
