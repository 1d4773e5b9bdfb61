#include "millwear/geometry/mesh_io.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace mw::geometry {

namespace {

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

/// Merges bit-identical vertices of a triangle soup.
class VertexMerger {
public:
    int add(const std::array<Real, 3>& p) {
        auto [it, inserted] = index_.try_emplace(p, static_cast<int>(coords_.size() / 3));
        if (inserted) coords_.insert(coords_.end(), p.begin(), p.end());
        return it->second;
    }
    std::vector<Real> take() { return std::move(coords_); }

private:
    std::map<std::array<Real, 3>, int> index_;
    std::vector<Real> coords_;
};

SurfaceMesh make_mesh(const std::string& path, std::vector<Real> v, std::vector<Triangle> t) {
    try {
        return SurfaceMesh(std::move(v), std::move(t));
    } catch (const std::invalid_argument& e) {
        throw InputError(path, "facets", e.what());
    }
}

void check_finite(const std::string& path, const std::string& record, std::int64_t line,
                  const std::array<Real, 3>& p) {
    for (const Real x : p) {
        if (!std::isfinite(x)) throw InputError(path, record, "non-finite coordinate", line);
    }
}

SurfaceMesh read_stl_binary(const std::string& path, const std::vector<char>& bytes) {
    std::uint32_t n = 0;
    std::memcpy(&n, bytes.data() + 80, 4);
    VertexMerger merger;
    std::vector<Triangle> tris;
    tris.reserve(n);
    for (std::uint32_t f = 0; f < n; ++f) {
        const char* rec = bytes.data() + 84 + 50 * static_cast<std::size_t>(f);
        Triangle tri{};
        for (int k = 0; k < 3; ++k) {
            float xyz[3];
            std::memcpy(xyz, rec + 12 + 12 * k, 12);
            const std::array<Real, 3> p{xyz[0], xyz[1], xyz[2]};
            check_finite(path, fmt::format("facet {}", f), 0, p);
            tri[k] = merger.add(p);
        }
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
            throw InputError(path, fmt::format("facet {}", f), "facet has coincident vertices");
        }
        tris.push_back(tri);
    }
    return make_mesh(path, merger.take(), std::move(tris));
}

SurfaceMesh read_stl_ascii(const std::string& path, const std::string& text) {
    std::istringstream in(text);
    std::string line_text;
    std::int64_t line = 0;
    VertexMerger merger;
    std::vector<Triangle> tris;
    Triangle tri{};
    int n_in_facet = -1; // -1: outside a facet
    bool saw_solid = false, saw_end = false;
    std::int64_t facet_line = 0;
    while (std::getline(in, line_text)) {
        ++line;
        std::istringstream ls(line_text);
        std::string word;
        if (!(ls >> word)) continue;
        word = lower(word);
        const std::string record = fmt::format("facet {}", tris.size());
        if (word == "solid") {
            saw_solid = true;
        } else if (word == "facet") {
            if (n_in_facet >= 0) throw InputError(path, record, "'facet' inside a facet", line);
            n_in_facet = 0;
            facet_line = line;
        } else if (word == "outer" || word == "endloop") {
            if (n_in_facet < 0)
                throw InputError(path, record, "'" + word + "' outside a facet", line);
        } else if (word == "vertex") {
            if (n_in_facet < 0) throw InputError(path, record, "'vertex' outside a facet", line);
            if (n_in_facet >= 3) throw InputError(path, record, "more than 3 vertices", line);
            std::array<Real, 3> p{};
            std::string extra;
            if (!(ls >> p[0] >> p[1] >> p[2]) || (ls >> extra)) {
                throw InputError(path, record, "vertex needs exactly 3 numbers", line);
            }
            check_finite(path, record, line, p);
            tri[n_in_facet++] = merger.add(p);
        } else if (word == "endfacet") {
            if (n_in_facet != 3) {
                throw InputError(path, record, "facet needs exactly 3 vertices", facet_line);
            }
            if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
                throw InputError(path, record, "facet has coincident vertices", facet_line);
            }
            tris.push_back(tri);
            n_in_facet = -1;
        } else if (word == "endsolid") {
            saw_end = true;
        } else {
            throw InputError(path, record, "unknown keyword '" + word + "'", line);
        }
    }
    if (!saw_solid) throw InputError(path, "header", "ascii STL must start with 'solid'", 1);
    if (n_in_facet >= 0) throw InputError(path, "facet", "file ends inside a facet", facet_line);
    if (!saw_end) throw InputError(path, "endsolid", "missing 'endsolid'", line);
    if (tris.empty()) throw InputError(path, "facets", "no facets");
    return make_mesh(path, merger.take(), std::move(tris));
}

std::vector<char> slurp(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(path, "file", "cannot open for reading");
    return std::vector<char>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// Next non-empty, non-comment line of an OFF file, split in words.
bool next_words(std::istream& in, std::int64_t& line, std::vector<std::string>& words) {
    std::string text;
    while (std::getline(in, text)) {
        ++line;
        const auto hash = text.find('#');
        if (hash != std::string::npos) text.resize(hash);
        std::istringstream ls(text);
        words.clear();
        for (std::string w; ls >> w;) words.push_back(w);
        if (!words.empty()) return true;
    }
    return false;
}

double parse_number(const std::string& path, const std::string& record, std::int64_t line,
                    const std::string& w) {
    std::size_t used = 0;
    double x = 0;
    try {
        x = std::stod(w, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (used != w.size() || !std::isfinite(x)) {
        throw InputError(path, record, "'" + w + "' is not a finite number", line);
    }
    return x;
}

long parse_count(const std::string& path, const std::string& record, std::int64_t line,
                 const std::string& w) {
    const double x = parse_number(path, record, line, w);
    if (x < 0 || x != std::floor(x) || x > 2e9) {
        throw InputError(path, record, "'" + w + "' must be a non-negative integer", line);
    }
    return static_cast<long>(x);
}

} // namespace

SurfaceMesh read_stl(const std::string& path) {
    const std::vector<char> bytes = slurp(path);
    if (bytes.size() >= 84) {
        std::uint32_t n = 0;
        std::memcpy(&n, bytes.data() + 80, 4);
        if (bytes.size() == 84 + 50 * static_cast<std::size_t>(n)) {
            if (n == 0) throw InputError(path, "header", "binary STL with no facets");
            return read_stl_binary(path, bytes);
        }
    }
    const std::string text(bytes.begin(), bytes.end());
    const auto first = text.find_first_not_of(" \t\r\n");
    if (first == std::string::npos || lower(text.substr(first, 5)) != "solid") {
        throw InputError(path, "header",
                         fmt::format("neither ascii STL (starts with 'solid') nor binary STL "
                                     "(84 + 50 n bytes); file has {} bytes",
                                     bytes.size()),
                         1);
    }
    return read_stl_ascii(path, text);
}

SurfaceMesh read_off(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw InputError(path, "file", "cannot open for reading");
    std::int64_t line = 0;
    std::vector<std::string> w;
    if (!next_words(in, line, w) || w[0] != "OFF") {
        throw InputError(path, "header", "first line must be 'OFF'", line);
    }
    if (w.size() == 1) {
        if (!next_words(in, line, w)) throw InputError(path, "counts", "missing counts", line);
    } else {
        w.erase(w.begin());
    }
    if (w.size() != 3) {
        throw InputError(path, "counts", "need 'n_vertices n_faces n_edges'", line);
    }
    const long nv = parse_count(path, "counts", line, w[0]);
    const long nf = parse_count(path, "counts", line, w[1]);
    if (nv < 3 || nf < 1)
        throw InputError(path, "counts", "need >= 3 vertices and >= 1 face", line);
    std::vector<Real> v;
    v.reserve(static_cast<std::size_t>(3 * nv));
    for (long q = 0; q < nv; ++q) {
        const std::string record = fmt::format("vertex {}", q);
        if (!next_words(in, line, w)) throw InputError(path, record, "file ends early", line);
        if (w.size() != 3) throw InputError(path, record, "need exactly 3 coordinates", line);
        for (int k = 0; k < 3; ++k) v.push_back(parse_number(path, record, line, w[k]));
    }
    std::vector<Triangle> tris;
    for (long q = 0; q < nf; ++q) {
        const std::string record = fmt::format("face {}", q);
        if (!next_words(in, line, w)) throw InputError(path, record, "file ends early", line);
        const long k = parse_count(path, record, line, w[0]);
        if (k != 3) throw InputError(path, record, "only triangles (3 vertices) are allowed", line);
        if (w.size() < 4) throw InputError(path, record, "needs 3 vertex indices", line);
        Triangle tri{};
        for (int c = 0; c < 3; ++c) {
            const long id = parse_count(path, record, line, w[static_cast<std::size_t>(c) + 1]);
            if (id >= nv) {
                throw InputError(path, record,
                                 fmt::format("vertex index {} outside [0, {})", id, nv), line);
            }
            tri[c] = static_cast<int>(id);
        }
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
            throw InputError(path, record, "face repeats a vertex", line);
        }
        tris.push_back(tri);
    }
    if (next_words(in, line, w))
        throw InputError(path, "faces", "extra data after the faces", line);
    return make_mesh(path, std::move(v), std::move(tris));
}

SurfaceMesh read_mesh(const std::string& path) {
    const std::string l = lower(path);
    auto ends_with = [&](const std::string& suffix) {
        return l.size() >= suffix.size() &&
               l.compare(l.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    if (ends_with(".stl")) return read_stl(path);
    if (ends_with(".off")) return read_off(path);
    throw InputError(path, "file", "unknown mesh format: allowed extensions .stl, .off");
}

void write_stl_ascii(const SurfaceMesh& mesh, const std::string& path, const std::string& name) {
    std::ofstream f(path);
    if (!f) throw std::runtime_error("cannot open " + path + " for writing");
    f << "solid " << name << '\n';
    for (int t = 0; t < mesh.n_triangles(); ++t) {
        const Vec3 n = mesh.normal(t);
        f << fmt::format("  facet normal {:.17g} {:.17g} {:.17g}\n    outer loop\n", n.x(), n.y(),
                         n.z());
        for (const int v : mesh.triangle(t)) {
            const auto p = mesh.vertex(v);
            f << fmt::format("      vertex {:.17g} {:.17g} {:.17g}\n", p.x(), p.y(), p.z());
        }
        f << "    endloop\n  endfacet\n";
    }
    f << "endsolid " << name << '\n';
    if (!f) throw std::runtime_error("write to " + path + " failed");
}

void write_stl_binary(const SurfaceMesh& mesh, const std::string& path) {
    std::ofstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error("cannot open " + path + " for writing");
    char header[80] = {};
    std::strncpy(header, "millwear binary STL", sizeof header - 1);
    f.write(header, 80);
    const auto n = static_cast<std::uint32_t>(mesh.n_triangles());
    f.write(reinterpret_cast<const char*>(&n), 4);
    for (int t = 0; t < mesh.n_triangles(); ++t) {
        float rec[12];
        const Vec3 nn = mesh.normal(t);
        for (int c = 0; c < 3; ++c) rec[c] = static_cast<float>(nn[c]);
        for (int k = 0; k < 3; ++k) {
            const auto p = mesh.vertex(mesh.triangle(t)[k]);
            for (int c = 0; c < 3; ++c) rec[3 + 3 * k + c] = static_cast<float>(p[c]);
        }
        f.write(reinterpret_cast<const char*>(rec), sizeof rec);
        const std::uint16_t attr = 0;
        f.write(reinterpret_cast<const char*>(&attr), 2);
    }
    if (!f) throw std::runtime_error("write to " + path + " failed");
}

void write_off(const SurfaceMesh& mesh, const std::string& path) {
    std::ofstream f(path);
    if (!f) throw std::runtime_error("cannot open " + path + " for writing");
    f << "OFF\n" << mesh.n_vertices() << ' ' << mesh.n_triangles() << " 0\n";
    for (int v = 0; v < mesh.n_vertices(); ++v) {
        const auto p = mesh.vertex(v);
        f << fmt::format("{:.17g} {:.17g} {:.17g}\n", p.x(), p.y(), p.z());
    }
    for (const auto& tri : mesh.triangles())
        f << "3 " << tri[0] << ' ' << tri[1] << ' ' << tri[2] << '\n';
    if (!f) throw std::runtime_error("write to " + path + " failed");
}

} // namespace mw::geometry
