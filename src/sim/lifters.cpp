// The lifters of a mill case: source, operators, checks, the wear grid (docs/geometry.md §4b).
#include "millwear/sim/lifters.hpp"

#include "millwear/core/error.hpp"
#include "millwear/liner/profile_ops.hpp"
#include "millwear/output/h5_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <ostream>

namespace mw::sim {
namespace fs = std::filesystem;

namespace {

const char* op_name(io::ProfileOpType t) {
    switch (t) {
    case io::ProfileOpType::shim:
        return "shim";
    case io::ProfileOpType::raise:
        return "raise";
    case io::ProfileOpType::reverse:
        return "reverse";
    }
    return "?";
}

liner::GridOptions grid_options(const io::CaseSpec& c) {
    const io::LifterSpec& l = *c.lifters;
    liner::GridOptions opt;
    opt.axial_segments = static_cast<int>(l.axial_segments);
    opt.discretisation = l.discretisation;
    if (l.pivot) {
        opt.pivot_s = (*l.pivot)[0];
        opt.pivot_h = (*l.pivot)[1];
    }
    if (l.segments) {
        opt.segments = static_cast<int>(*l.segments);
        opt.resample = liner::Resample::corners;
        opt.spacing = l.cell_spacing == io::CellSpacing::uniform ? liner::Spacing::uniform
                                                                 : liner::Spacing::graded;
    } else {
        opt.resample = liner::Resample::keep;
    }
    opt.source = c.source.string();
    return opt;
}

std::string source_key(const io::LifterSpec& l) {
    if (l.from) return "lifters.from";
    if (l.height_grid) return "lifters.height_grid";
    if (l.shape) return "lifters.shape";
    return "lifters.profile";
}

} // namespace

StoredProfile read_wear_step(const fs::path& file, std::optional<std::int64_t> step) {
    const output::H5Reader f(file, "lifters.from");
    const std::string name = file.string();
    StoredProfile out;
    if (!f.exists("/wear"))
        throw InputError(name, "/wear", "the result file has no wear steps (a run with [wear])");
    const auto k = f.attr_double("/wear", "steps");
    if (!k) throw InputError(name, "/wear", "attribute `steps` missing");
    out.steps = static_cast<std::int64_t>(std::llround(*k));
    out.step = step.value_or(out.steps);
    if (out.step < 0 || out.step > out.steps)
        throw InputError(name, "lifters.from",
                         fmt::format("step {} is not stored: the file holds /wear/step_000 (before "
                                     "the first step) to /wear/step_{:03} (after the last)",
                                     out.step, out.steps));
    const std::string grp = fmt::format("/wear/step_{:03}", out.step);
    std::vector<hsize_t> dh, ds, dz;
    const std::vector<Real> h = f.read(grp + "/height", dh);
    const std::vector<Real> s = f.read(grp + "/s", ds);
    const std::vector<Real> z = f.read("/cells/z_nodes", dz);
    if (dh.size() != 2 || dh[0] < 2 || dz.size() != 1 || dh[1] != dz[0] || ds != dh)
        throw InputError(name, grp,
                         "height and s must be [n+1, m+1] with n >= 1 and m + 1 the length of "
                         "/cells/z_nodes");
    const std::size_t n1 = dh[0], m1 = dh[1];
    out.table.source = fmt::format("{}:{}", name, grp);
    out.table.z = z;
    out.table.h = h;
    for (std::size_t i = 0; i < n1; ++i) {
        for (std::size_t j = 1; j < m1; ++j)
            if (s[i * m1 + j] != s[i * m1])
                throw InputError(name, grp + "/s",
                                 fmt::format("node {} has s = {} m at z node 0 and {} m at z node "
                                             "{}: the radial discretisation moved the nodes "
                                             "differently along the mill, and lifters.from "
                                             "takes heights on common s rows",
                                             i, s[i * m1], s[i * m1 + j], j));
        out.table.s.push_back(s[i * m1]);
    }
    // service_hours is cumulative at the end of a step; the profile of step k existed at the
    // end of step k - 1, the profile of step 0 at the start of that run
    auto hours = out.step == 0 ? f.attr_double("/summary", "start_service_hours")
                               : f.attr_double(fmt::format("/wear/step_{:03}", out.step - 1),
                                               "service_hours");
    if (hours && std::isnan(*hours)) hours.reset(); // a run without real time (no wear law)
    out.service_hours_given = hours.has_value();
    out.service_hours = hours.value_or(0.0);
    if (!std::isfinite(out.service_hours) || out.service_hours < 0)
        throw InputError(name, grp,
                         fmt::format("service hours {} must be >= 0", out.service_hours));
    return out;
}

namespace {

/// Appends one stage per operator of `ops` to src (keys `prefix`.K), each checked to fit the
/// mill; `start_key` names the starting stage in the check's message.
void apply_operators(const io::CaseSpec& c, const std::vector<io::ProfileOpSpec>& ops,
                     const std::string& prefix, const std::string& start_key, LifterSource& src) {
    if (ops.empty()) return;
    const std::string file = c.source.string();
    const Real R = 0.5 * c.mill->diameter;
    Real d_max = 0;
    if (c.charge)
        for (const auto& sz : c.charge->sizes) d_max = std::max(d_max, sz.diameter);
    const liner::LifterFit fit{R, static_cast<int>(c.lifters->count), d_max};
    auto check = [&](const LifterStage& s, const liner::OpSite& site) {
        if (s.profile)
            liner::check_lifter_fits(*s.profile, fit, site);
        else
            liner::check_lifter_fits(*s.table, fit, site);
    };
    check(src.stages.back(), {file, start_key, 0});
    for (std::size_t k = 0; k < ops.size(); ++k) {
        const io::ProfileOpSpec& op = ops[k];
        const liner::OpSite site{file, fmt::format("{}.{}", prefix, k), op.line};
        LifterStage next = src.stages.back();
        switch (op.type) {
        case io::ProfileOpType::shim: {
            const Real base = next.profile ? next.profile->s.back() - next.profile->s.front()
                                           : next.table->s.back() - next.table->s.front();
            next.tilt_deg = liner::shim_tilt(base, op.height, R, site) * 180 / pi;
            if (next.profile)
                next.profile = liner::shim_profile(*next.profile, op.height, R, site);
            else
                next.table = liner::shim_table(*next.table, op.height, R, site);
            break;
        }
        case io::ProfileOpType::raise:
            next.tilt_deg = 0;
            if (next.profile)
                next.profile = liner::raise_profile(*next.profile, op.height);
            else
                next.table = liner::raise_table(*next.table, op.height);
            break;
        case io::ProfileOpType::reverse:
            next.tilt_deg = 0;
            if (next.profile)
                next.profile = liner::reverse_profile(*next.profile);
            else
                next.table = liner::reverse_table(*next.table);
            break;
        }
        next.label = op.type == io::ProfileOpType::reverse
                         ? fmt::format("{}: reverse", site.key)
                         : fmt::format("{}: {} {} m", site.key, op_name(op.type), op.height);
        check(next, site);
        src.stages.push_back(std::move(next));
    }
}

} // namespace

LifterSource lifter_source(const io::CaseSpec& c) {
    const io::LifterSpec& l = *c.lifters;
    const std::string file = c.source.string();
    LifterSource src;
    LifterStage st;
    if (l.from) {
        src.stored = read_wear_step(l.from->file, l.from->step);
        st.label =
            fmt::format("lifters.from = \"{}\" (/wear/step_{:03})", l.from->text, src.stored->step);
        st.table = src.stored->table;
    } else if (l.height_grid) {
        st.label = fmt::format("lifters.height_grid = \"{}\"", l.height_grid->string());
        st.table = liner::read_height_table_csv(l.height_grid->string());
    } else if (l.profile) {
        st.label = fmt::format("lifters.profile = \"{}\"", l.profile->string());
        st.profile = liner::read_profile_csv(l.profile->string());
    } else {
        const io::LifterShapeSpec& s = *l.shape;
        st.label = "[lifters.shape]";
        st.profile = s.type == io::ShapeType::rectangle
                         ? liner::rectangle_profile(s.width, s.height, file)
                         : liner::trapezoid_profile(s.width, s.height, s.front_angle_deg,
                                                    s.back_angle_deg, file);
    }
    src.stages.push_back(std::move(st));
    apply_operators(c, l.operators, "lifters.operators", source_key(l), src);
    return src;
}

std::vector<LifterSource> kind_sources(const io::CaseSpec& c) {
    const io::LifterSpec& l = *c.lifters;
    std::vector<LifterSource> out;
    std::optional<LifterSource> own; // the case's lifter, read once
    for (std::size_t q = 0; q < l.kinds.size(); ++q) {
        const io::LifterKindSpec& kd = l.kinds[q];
        const std::string key = fmt::format("lifters.kinds.{}", q);
        LifterSource src;
        std::string start_key;
        if (!kd.has_source()) {
            if (!own) own = lifter_source(c);
            src = *own;
            start_key = key;
        } else {
            LifterStage st;
            if (kd.from) {
                src.stored = read_wear_step(kd.from->file, kd.from->step);
                st.label = fmt::format("{}.from = \"{}\" (/wear/step_{:03})", key, kd.from->text,
                                       src.stored->step);
                st.table = src.stored->table;
                start_key = key + ".from";
            } else if (kd.height_grid) {
                st.label = fmt::format("{}.height_grid = \"{}\"", key, kd.height_grid->string());
                st.table = liner::read_height_table_csv(kd.height_grid->string());
                start_key = key + ".height_grid";
            } else {
                st.label = fmt::format("{}.profile = \"{}\"", key, kd.profile->string());
                st.profile = liner::read_profile_csv(kd.profile->string());
                start_key = key + ".profile";
            }
            src.stages.push_back(std::move(st));
        }
        apply_operators(c, kd.operators, key + ".operators", start_key, src);
        out.push_back(std::move(src));
    }
    return out;
}

liner::LifterGrid lifter_grid(const io::CaseSpec& c, const LifterStage& stage) {
    liner::GridOptions opt = grid_options(c);
    // a height table (a stored wear step, lifters.height_grid) defines its own nodes: the
    // case's lifters.segments (allowed with [[lifters.kinds]] of other sources) does not apply
    if (stage.table) opt.resample = liner::Resample::keep;
    const Real length = c.mill->length;
    if (stage.table) return liner::make_grid(*stage.table, length, opt);
    return liner::make_grid(*stage.profile, length, opt);
}

Real stage_area(const LifterStage& stage, Real radius) {
    if (stage.profile) return liner::cross_section_area(*stage.profile, radius);
    const liner::HeightTable& t = *stage.table;
    const std::size_t nz = t.z.size();
    std::vector<Real> h(t.s.size());
    Real sum = 0;
    for (std::size_t j = 0; j < nz; ++j) {
        for (std::size_t i = 0; i < t.s.size(); ++i) h[i] = t.h[i * nz + j];
        sum += liner::cross_section_area(t.s, h, radius);
    }
    return sum / static_cast<Real>(nz);
}

Real stage_max_height(const LifterStage& stage) {
    const std::vector<Real>& h = stage.profile ? stage.profile->h : stage.table->h;
    return *std::max_element(h.begin(), h.end());
}

void write_lifter_stages(const io::CaseSpec& c, const LifterSource& src, const fs::path& dir,
                         std::ostream& out) {
    const Real R = 0.5 * c.mill->diameter;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw InputError(dir.string(), "-o", "cannot create the folder: " + ec.message());
    out << fmt::format("lifters of {}: {} around a shell of R = {} m (pitch {:.6g} m)\n",
                       c.source.string(), c.lifters->count, R,
                       2 * pi * R / static_cast<Real>(c.lifters->count));
    for (std::size_t k = 0; k < src.stages.size(); ++k) {
        const LifterStage& st = src.stages[k];
        const fs::path p = dir / fmt::format("stage_{}.csv", k);
        std::ofstream f(p);
        if (!f) throw InputError(p.string(), "-o", "cannot write");
        f << "# millwear profile: stage " << k << ", " << st.label << "\n";
        f << fmt::format("# case {}; shell radius R = {:.17g} m\n", c.source.string(), R);
        if (st.tilt_deg != 0) f << fmt::format("# shim tilt {:.17g} deg\n", st.tilt_deg);
        const std::vector<Real>& s = st.profile ? st.profile->s : st.table->s;
        if (st.profile) {
            f << "s_m,h_m\n";
            for (std::size_t i = 0; i < s.size(); ++i)
                f << fmt::format("{:.17g},{:.17g}\n", s[i], st.profile->h[i]);
        } else {
            const liner::HeightTable& t = *st.table;
            f << "s_m";
            for (Real z : t.z) f << fmt::format(",{:.17g}", z);
            f << "\n";
            for (std::size_t i = 0; i < s.size(); ++i) {
                f << fmt::format("{:.17g}", s[i]);
                for (std::size_t j = 0; j < t.z.size(); ++j)
                    f << fmt::format(",{:.17g}", t.h[i * t.z.size() + j]);
                f << "\n";
            }
        }
        if (!f) throw InputError(p.string(), "-o", "cannot write");
        out << fmt::format(
            "stage {}: {}: {} nodes, s {:.6g} .. {:.6g} m, max height {:.6g} m, "
            "area above the shell {:.6g} m^2{} -> {}\n",
            k, st.label, s.size(), s.front(), s.back(), stage_max_height(st), stage_area(st, R),
            st.tilt_deg != 0 ? fmt::format(", tilt {:.4g} deg", st.tilt_deg) : "", p.string());
    }
    if (src.stored)
        out << fmt::format("starting age {} h{}\n", src.stored->service_hours,
                           src.stored->service_hours_given ? ""
                                                           : " (the file has no service hours)");
}

} // namespace mw::sim
