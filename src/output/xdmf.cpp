#include "millwear/output/xdmf.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <limits>
#include <unistd.h>

namespace mw::output {

namespace fs = std::filesystem;

namespace {
/// Rows of a dataset of shape [n] (ncomp 0) or [n, ncomp], or -1 if absent or of another shape.
std::int64_t rows_of(const H5File& f, const std::string& path, hsize_t ncomp) {
    if (!f.exists(path)) return -1;
    const auto d = f.dims(path);
    if (ncomp == 0 && d.size() == 1) return static_cast<std::int64_t>(d[0]);
    if (ncomp > 0 && d.size() == 2 && d[1] == ncomp) return static_cast<std::int64_t>(d[0]);
    return -1;
}

std::string xml_escape(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
        case '&':
            out += "&amp;";
            break;
        case '<':
            out += "&lt;";
            break;
        case '>':
            out += "&gt;";
            break;
        case '"':
            out += "&quot;";
            break;
        default:
            out += c;
        }
    }
    return out;
}

std::string item(const std::string& h5, const std::string& path, std::int64_t n, int ncomp,
                 bool integer) {
    const std::string dims = ncomp > 1 ? fmt::format("{} {}", n, ncomp) : fmt::format("{}", n);
    return fmt::format("<DataItem Dimensions=\"{}\" NumberType=\"{}\" Precision=\"8\" "
                       "Format=\"HDF\">{}:{}</DataItem>",
                       dims, integer ? "Int" : "Float", h5, path);
}

std::string attribute(const std::string& h5, const std::string& name, const std::string& path,
                      std::int64_t n, int ncomp, bool integer, const char* center) {
    return fmt::format("      <Attribute Name=\"{}\" AttributeType=\"{}\" Center=\"{}\">\n"
                       "        {}\n      </Attribute>\n",
                       name, ncomp == 3 ? "Vector" : "Scalar", center,
                       item(h5, path, n, ncomp, integer));
}
} // namespace

XdmfContent xdmf_content(const H5File& f) {
    XdmfContent c;
    const std::int64_t n = rows_of(f, "/particles/final/position", 3);
    if (n > 0) {
        c.n_particles = n;
        c.radius = rows_of(f, "/particles/final/radius", 0) == n;
        c.velocity = rows_of(f, "/particles/final/velocity", 3) == n;
        c.angular_velocity = rows_of(f, "/particles/final/angular_velocity", 3) == n;
        c.id = rows_of(f, "/particles/final/id", 0) == n;
        if (c.id) {
            const auto ids = f.read_int64("/particles/final/id");
            c.id_is_row = true;
            for (std::size_t k = 0; k < ids.size(); ++k)
                c.id_is_row = c.id_is_row && ids[k] == static_cast<std::int64_t>(k);
        }
        if (f.has_attr("/particles/final", "time"))
            c.time = f.attr_double("/particles/final", "time");
    }
    if (f.exists("/particles/trajectory/position") && f.exists("/particles/trajectory/time")) {
        const auto d = f.dims("/particles/trajectory/position");
        const auto t = f.dims("/particles/trajectory/time");
        if (d.size() == 3 && d[2] == 3 && t.size() == 1 && t[0] == d[0] && d[0] > 0) {
            c.frame_times = f.read_double("/particles/trajectory/time");
            if (c.n_particles == 0) c.n_particles = static_cast<std::int64_t>(d[1]);
            auto same = [&](const char* p) { return f.exists(p) && f.dims(p) == d; };
            c.frame_velocity = same("/particles/trajectory/velocity");
            c.frame_angular_velocity = same("/particles/trajectory/angular_velocity");
            if (static_cast<std::int64_t>(d[1]) != c.n_particles) c.frame_times.clear();
        }
    }
    const std::int64_t v = rows_of(f, "/mesh/vertices", 3);
    const std::int64_t t = rows_of(f, "/mesh/triangles", 3);
    if (v > 0 && t > 0) {
        c.n_vertices = v;
        c.n_triangles = t;
        c.impact_energy = rows_of(f, "/facets/impact_energy", 0) == t;
        c.abrasion_energy = rows_of(f, "/facets/abrasion_energy", 0) == t;
        c.impact_energy_per_area = rows_of(f, "/facets/impact_energy_per_area", 0) == t;
        c.abrasion_energy_per_area = rows_of(f, "/facets/abrasion_energy_per_area", 0) == t;
    }
    bool hours = true;
    for (std::int64_t k = 0;; ++k) {
        const std::string grp = fmt::format("/wear/step_{:03}", k);
        const std::int64_t wv = rows_of(f, grp + "/mesh/vertices", 3);
        const std::int64_t wt = wv > 0 ? rows_of(f, grp + "/mesh/triangles", 3) : -1;
        if (wv <= 0 || wt <= 0) break;
        WearFrame w;
        w.step = k;
        w.n_vertices = wv;
        w.n_triangles = wt;
        w.impact_energy_per_area = rows_of(f, grp + "/facets/impact_energy_per_area", 0) == wt;
        w.abrasion_energy_per_area = rows_of(f, grp + "/facets/abrasion_energy_per_area", 0) == wt;
        w.height_loss = rows_of(f, grp + "/facets/height_loss", 0) == wt;
        w.time = f.has_attr(grp + "/mesh", "service_hours")
                     ? f.attr_double(grp + "/mesh", "service_hours")
                     : std::numeric_limits<double>::quiet_NaN();
        hours = hours && std::isfinite(w.time);
        c.wear_frames.push_back(w);
    }
    c.wear_time_is_hours = hours && !c.wear_frames.empty();
    if (!c.wear_time_is_hours)
        for (auto& w : c.wear_frames) w.time = static_cast<double>(w.step);
    return c;
}

namespace {

/// The document's head up to the opening of its top collection grid `name` of `type`
/// ("Spatial", "Temporal").
std::string xdmf_open(const char* name, const char* type) {
    return fmt::format("<?xml version=\"1.0\" ?>\n"
                       "<Xdmf xmlns:xi=\"http://www.w3.org/2001/XInclude\" Version=\"3.0\">\n"
                       "  <Domain>\n"
                       "    <Grid Name=\"{}\" GridType=\"Collection\" CollectionType=\"{}\">\n",
                       name, type);
}

} // namespace

std::string xdmf_text(const std::string& h5_ref, const XdmfContent& c) {
    const std::string h5 = xml_escape(h5_ref);
    std::string s = xdmf_open("millwear", "Spatial");
    s += fmt::format("    <Time Value=\"{:.17g}\"/>\n", c.time);
    if (c.n_particles > 0) {
        const std::int64_t n = c.n_particles;
        s += "    <Grid Name=\"balls\" GridType=\"Uniform\">\n";
        // ParaView's Xdmf3 reader makes no cells of a Polyvertex without connectivity; the ids
        // (row k holds k) are exactly the connectivity 0..N-1.
        if (c.id_is_row)
            s += fmt::format("      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\" "
                             "NodesPerElement=\"1\">\n        {}\n      </Topology>\n",
                             n, item(h5, "/particles/final/id", n, 1, true));
        else
            s += fmt::format("      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\" "
                             "NodesPerElement=\"1\"/>\n",
                             n);
        s += fmt::format("      <Geometry GeometryType=\"XYZ\">\n        {}\n      </Geometry>\n",
                         item(h5, "/particles/final/position", n, 3, false));
        if (c.radius) s += attribute(h5, "radius", "/particles/final/radius", n, 1, false, "Node");
        if (c.velocity)
            s += attribute(h5, "velocity", "/particles/final/velocity", n, 3, false, "Node");
        if (c.angular_velocity)
            s += attribute(h5, "angular_velocity", "/particles/final/angular_velocity", n, 3, false,
                           "Node");
        if (c.id) s += attribute(h5, "id", "/particles/final/id", n, 1, true, "Node");
        s += "    </Grid>\n";
    }
    if (c.n_vertices > 0 && c.n_triangles > 0) {
        const std::int64_t f = c.n_triangles;
        s += "    <Grid Name=\"lifters\" GridType=\"Uniform\">\n";
        s += fmt::format("      <Topology TopologyType=\"Triangle\" NumberOfElements=\"{}\">\n"
                         "        {}\n      </Topology>\n",
                         f, item(h5, "/mesh/triangles", f, 3, true));
        s += fmt::format("      <Geometry GeometryType=\"XYZ\">\n        {}\n      </Geometry>\n",
                         item(h5, "/mesh/vertices", c.n_vertices, 3, false));
        // the first scalar is the one ParaView colours by when the file is opened
        if (c.impact_energy_per_area)
            s += attribute(h5, "impact_energy_per_area", "/facets/impact_energy_per_area", f, 1,
                           false, "Cell");
        if (c.abrasion_energy_per_area)
            s += attribute(h5, "abrasion_energy_per_area", "/facets/abrasion_energy_per_area", f, 1,
                           false, "Cell");
        if (c.impact_energy)
            s += attribute(h5, "impact_energy", "/facets/impact_energy", f, 1, false, "Cell");
        if (c.abrasion_energy)
            s += attribute(h5, "abrasion_energy", "/facets/abrasion_energy", f, 1, false, "Cell");
        s += "    </Grid>\n";
    }
    s += "    </Grid>\n  </Domain>\n</Xdmf>\n";
    return s;
}

namespace {
/// One frame of a [T, N, ncomp] dataset as an XDMF HyperSlab DataItem.
std::string frame_item(const std::string& h5, const std::string& path, std::size_t t,
                       std::size_t n_frames, std::int64_t n, int ncomp) {
    return fmt::format(
        "<DataItem ItemType=\"HyperSlab\" Dimensions=\"{1} {2}\">\n"
        "          <DataItem Dimensions=\"3 3\" Format=\"XML\">{0} 0 0 1 1 1 1 {1} {2}</DataItem>\n"
        "          <DataItem Dimensions=\"{3} {1} {2}\" NumberType=\"Float\" Precision=\"8\" "
        "Format=\"HDF\">{4}:{5}</DataItem>\n        </DataItem>",
        t, n, ncomp, n_frames, h5, path);
}

/// The HDF5 file as the XDMF file refers to it: relative to the XDMF file's folder, so that the
/// pair can be moved together.
std::string h5_reference(const fs::path& xdmf, const fs::path& h5) {
    fs::path dir = xdmf.parent_path();
    std::error_code ec;
    fs::path ref =
        fs::relative(fs::absolute(h5, ec), fs::absolute(dir.empty() ? "." : dir, ec), ec);
    if (ec || ref.empty()) ref = fs::absolute(h5);
    return ref.generic_string();
}

/// Writes `text` to `path` + ".tmp", fsyncs and renames it onto `path`.
void write_text_atomic(const fs::path& path, const std::string& text) {
    fs::path tmp = path;
    tmp += ".tmp";
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0)
        throw RunFailure(fmt::format("{}: cannot create: {}", tmp.string(), std::strerror(errno)));
    std::size_t done = 0;
    bool ok = true;
    while (done < text.size()) {
        const ssize_t w = ::write(fd, text.data() + done, text.size() - done);
        if (w <= 0) {
            ok = false;
            break;
        }
        done += static_cast<std::size_t>(w);
    }
    ok = ok && ::fsync(fd) == 0;
    ok = (::close(fd) == 0) && ok;
    if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
        const std::string why = std::strerror(errno);
        std::error_code ec;
        fs::remove(tmp, ec);
        throw RunFailure(fmt::format("{}: cannot write: {}", path.string(), why));
    }
}
} // namespace

void write_xdmf(const fs::path& xdmf, const fs::path& h5, const XdmfContent& content) {
    write_text_atomic(xdmf, xdmf_text(h5_reference(xdmf, h5), content));
}

std::string xdmf_trajectory_text(const std::string& h5_ref, const XdmfContent& c) {
    const std::string h5 = xml_escape(h5_ref);
    const std::int64_t n = c.n_particles;
    const std::size_t T = c.frame_times.size();
    std::string s = xdmf_open("trajectory", "Temporal");
    for (std::size_t t = 0; t < T; ++t) {
        s += fmt::format("    <Grid Name=\"frame_{}\" GridType=\"Uniform\">\n", t);
        s += fmt::format("      <Time Value=\"{:.17g}\"/>\n", c.frame_times[t]);
        s += fmt::format("      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\" "
                         "NodesPerElement=\"1\"/>\n",
                         n);
        s += fmt::format("      <Geometry GeometryType=\"XYZ\">\n        {}\n      </Geometry>\n",
                         frame_item(h5, "/particles/trajectory/position", t, T, n, 3));
        auto vec = [&](const char* name, const char* path) {
            s += fmt::format("      <Attribute Name=\"{}\" AttributeType=\"Vector\" "
                             "Center=\"Node\">\n        {}\n      </Attribute>\n",
                             name, frame_item(h5, path, t, T, n, 3));
        };
        if (c.frame_velocity) vec("velocity", "/particles/trajectory/velocity");
        if (c.frame_angular_velocity)
            vec("angular_velocity", "/particles/trajectory/angular_velocity");
        if (c.radius) s += attribute(h5, "radius", "/particles/final/radius", n, 1, false, "Node");
        if (c.id) s += attribute(h5, "id", "/particles/final/id", n, 1, true, "Node");
        s += "    </Grid>\n";
    }
    s += "    </Grid>\n  </Domain>\n</Xdmf>\n";
    return s;
}

void write_xdmf_trajectory(const fs::path& xdmf, const fs::path& h5, const XdmfContent& c) {
    if (c.frame_times.empty() || c.n_particles <= 0)
        throw RunFailure(xdmf.string() + ": no trajectory frames to describe");
    write_text_atomic(xdmf, xdmf_trajectory_text(h5_reference(xdmf, h5), c));
}

std::string xdmf_wear_text(const std::string& h5_ref, const XdmfContent& c) {
    const std::string h5 = xml_escape(h5_ref);
    std::string s = xdmf_open("wear", "Temporal");
    for (const WearFrame& w : c.wear_frames) {
        const std::string grp = fmt::format("/wear/step_{:03}", w.step);
        const std::int64_t f = w.n_triangles;
        s += fmt::format("    <Grid Name=\"step_{:03}\" GridType=\"Uniform\">\n", w.step);
        s += fmt::format("      <Time Value=\"{:.17g}\"/>\n", w.time);
        s += fmt::format("      <Topology TopologyType=\"Triangle\" NumberOfElements=\"{}\">\n"
                         "        {}\n      </Topology>\n",
                         f, item(h5, grp + "/mesh/triangles", f, 3, true));
        s += fmt::format("      <Geometry GeometryType=\"XYZ\">\n        {}\n      </Geometry>\n",
                         item(h5, grp + "/mesh/vertices", w.n_vertices, 3, false));
        // the first scalar is the one ParaView colours by when the file is opened
        if (w.impact_energy_per_area)
            s += attribute(h5, "impact_energy_per_area", grp + "/facets/impact_energy_per_area", f,
                           1, false, "Cell");
        if (w.abrasion_energy_per_area)
            s += attribute(h5, "abrasion_energy_per_area", grp + "/facets/abrasion_energy_per_area",
                           f, 1, false, "Cell");
        if (w.height_loss)
            s += attribute(h5, "height_loss", grp + "/facets/height_loss", f, 1, false, "Cell");
        s += "    </Grid>\n";
    }
    s += "    </Grid>\n  </Domain>\n</Xdmf>\n";
    return s;
}

void write_xdmf_wear(const fs::path& xdmf, const fs::path& h5, const XdmfContent& c) {
    if (c.wear_frames.empty()) throw RunFailure(xdmf.string() + ": no wear frames to describe");
    write_text_atomic(xdmf, xdmf_wear_text(h5_reference(xdmf, h5), c));
}

fs::path wear_xdmf_path(const fs::path& h5) {
    fs::path p = h5;
    p.replace_extension(".wear.xdmf");
    return p;
}

} // namespace mw::output
