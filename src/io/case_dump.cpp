/// \file
/// The resolved case as TOML (millwear/io/case_dump.hpp). One section per table of the case
/// file, in the order of docs/case-reference.md; keys that exclude each other are written as the
/// case chose them (scene.dt or scene.dt_fraction, charge.filling or charge.count, ...).
#include "millwear/io/case_dump.hpp"

#include <fmt/format.h>

#include <cmath>
#include <string>

namespace mw::io {
namespace {

std::string quote(const std::string& s) {
    std::string q = "\"";
    for (char ch : s) {
        const auto u = static_cast<unsigned char>(ch);
        switch (ch) {
        case '"':
            q += "\\\"";
            break;
        case '\\':
            q += "\\\\";
            break;
        case '\n':
            q += "\\n";
            break;
        case '\t':
            q += "\\t";
            break;
        case '\r':
            q += "\\r";
            break;
        default:
            if (u < 0x20 || u == 0x7f)
                q += fmt::format("\\u{:04x}", u);
            else
                q += ch;
        }
    }
    return q + "\"";
}

/// A TOML float: the shortest text that reads back as the same double, always with a '.' or an
/// exponent (so that it is not read as an integer).
std::string real(Real v) {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    std::string s = fmt::format("{}", v);
    if (s.find_first_of(".eE") == std::string::npos) s += ".0";
    return s;
}

std::string real3(const Real3& v) {
    return fmt::format("[{}, {}, {}]", real(v[0]), real(v[1]), real(v[2]));
}

std::string boolean(bool b) {
    return b ? "true" : "false";
}

class Writer {
public:
    void table(const std::string& name) { out_ += fmt::format("\n[{}]\n", name); }
    void array_table(const std::string& name) { out_ += fmt::format("\n[[{}]]\n", name); }
    void key(const std::string& k, const std::string& value) {
        out_ += fmt::format("{} = {}\n", k, value);
    }
    void comment(const std::string& text) { out_ += "# " + text + "\n"; }
    std::string take() { return std::move(out_); }

private:
    std::string out_;
};

const char* name_of(ContactModel m) {
    return name(m).data();
}
const char* name_of(TensileMode m) {
    return name(m).data();
}
const char* name_of(SlabBalance b) {
    return b == SlabBalance::time ? "time" : "count";
}
const char* name_of(CriticalDiameter d) {
    return d == CriticalDiameter::shell ? "shell" : "shell_minus_ball";
}
const char* name_of(Discretisation d) {
    return name(d).data();
}
const char* name_of(ShapeType t) {
    return t == ShapeType::trapezoid ? "trapezoid" : "rectangle";
}
const char* name_of(Coplanarity c) {
    return name(c).data();
}
const char* name_of(NegativeWear n) {
    return n == NegativeWear::penalty ? "penalty" : "bound";
}
const char* name_of(CellSpacing c) {
    return c == CellSpacing::uniform ? "uniform" : "graded";
}
const char* name_of(FractionBasis b) {
    return b == FractionBasis::number ? "number" : "mass";
}
const char* name_of(ProfileOpType t) {
    return t == ProfileOpType::shim ? "shim" : t == ProfileOpType::reverse ? "reverse" : "raise";
}
const char* name_of(FixedNodes f) {
    return f == FixedNodes::thesis ? "thesis" : "isolated";
}
const char* name_of(WearEnergies e) {
    return e == WearEnergies::surrogate ? "surrogate" : "dem";
}

} // namespace

std::string resolved_case_toml(const CaseSpec& c) {
    Writer w;
    w.comment(fmt::format("The case {} as this run resolved it: defaults filled in, --set "
                          "overrides applied, paths resolved.",
                          c.source.string()));
    if (!c.title.empty()) w.key("title", quote(c.title));

    w.table("scene");
    const SceneSpec& sc = c.scene;
    w.key("gravity", real3(sc.gravity));
    if (sc.dt)
        w.key("dt", real(*sc.dt));
    else
        w.key("dt_fraction", real(sc.dt_fraction));
    w.key("skin", real(sc.skin));
    w.key("balance", quote(name_of(sc.balance)));
    if (sc.duration) w.key("duration", real(*sc.duration));
    if (sc.steps) w.key("steps", fmt::format("{}", *sc.steps));

    w.table("contact");
    w.key("model", quote(name_of(c.contact.model)));
    w.key("tensile", quote(name_of(c.contact.tensile)));
    w.key("smooth_fold_deg", real(c.contact.smooth_fold_deg));
    if (c.contact.linear) {
        w.table("contact.linear");
        w.key("k_n", real(c.contact.linear->k_n));
        w.key("k_t", real(c.contact.linear->k_t));
        w.key("tangential_damping_ratio", real(c.contact.linear->tangential_damping_ratio));
    }

    for (const MaterialSpec& m : c.materials) {
        w.array_table("materials");
        w.key("name", quote(m.name));
        if (m.density) w.key("density", real(*m.density));
        if (m.youngs_modulus) w.key("youngs_modulus", real(*m.youngs_modulus));
        w.key("poisson_ratio", real(m.poisson_ratio));
    }
    for (const InteractionSpec& i : c.interactions) {
        w.array_table("interactions");
        w.key("pair", fmt::format("[{}, {}]", quote(i.pair[0]), quote(i.pair[1])));
        w.key("friction", real(i.friction));
        w.key("restitution", real(i.restitution));
    }
    for (const ParticleSpec& p : c.particles) {
        w.array_table("particles");
        w.key("position", real3(p.position));
        w.key("velocity", real3(p.velocity));
        w.key("angular_velocity", real3(p.angular_velocity));
        w.key("radius", real(p.radius));
        w.key("material", quote(p.material));
    }
    for (const WallSpec& wl : c.walls) {
        w.array_table("walls");
        if (wl.type == WallType::plane) {
            w.key("type", quote("plane"));
            w.key("point", real3(wl.point));
            w.key("normal", real3(wl.normal));
        } else {
            w.key("type", quote("mesh"));
            w.key("file", quote(wl.file.string()));
            w.key("scale", real(wl.scale));
            w.key("offset", real3(wl.offset));
        }
        w.key("material", quote(wl.material));
    }

    if (c.mill) {
        const MillSpec& m = *c.mill;
        w.table("mill");
        w.key("diameter", real(m.diameter));
        w.key("length", real(m.length));
        w.key("material", quote(m.material));
        w.key("end_wall_material", quote(m.end_wall_material));
        w.table("mill.speed");
        if (m.speed.fraction_critical) w.key("fraction_critical", real(*m.speed.fraction_critical));
        if (m.speed.rpm) w.key("rpm", real(*m.speed.rpm));
        w.key("critical_diameter", quote(name_of(m.speed.critical_diameter)));
    }
    if (c.lifters) {
        const LifterSpec& l = *c.lifters;
        w.table("lifters");
        w.key("count", fmt::format("{}", l.count));
        if (l.from) {
            w.key("from", quote(l.from->file.string() + ":" +
                                (l.from->step ? fmt::format("{}", *l.from->step) : "last")));
        } else if (l.profile) {
            w.key("profile", quote(l.profile->string()));
        }
        if (l.height_grid) {
            w.key("height_grid", quote(l.height_grid->string()));
        } else if (!l.from) {
            if (l.segments) {
                w.key("segments", fmt::format("{}", *l.segments));
                w.key("cell_spacing", quote(name_of(l.cell_spacing)));
            }
            w.key("axial_segments", fmt::format("{}", l.axial_segments));
        }
        w.key("discretisation", quote(name_of(l.discretisation)));
        if (l.pivot)
            w.key("pivot", fmt::format("[{}, {}]", real((*l.pivot)[0]), real((*l.pivot)[1])));
        w.key("material", quote(l.material));
        w.key("angle_offset_deg", real(l.angle_offset_deg));
        if (!l.kinds.empty() || l.pattern != std::vector<std::int64_t>{0}) {
            std::string p;
            for (const std::int64_t q : l.pattern)
                p += fmt::format("{}{}", p.empty() ? "" : ", ", q);
            w.key("pattern", "[" + p + "]");
        }
        if (l.shape) {
            const LifterShapeSpec& s = *l.shape;
            w.table("lifters.shape");
            w.key("type", quote(name_of(s.type)));
            w.key("width", real(s.width));
            w.key("height", real(s.height));
            if (s.type == ShapeType::trapezoid) {
                w.key("front_angle_deg", real(s.front_angle_deg));
                w.key("back_angle_deg", real(s.back_angle_deg));
            }
        }
        for (const ProfileOpSpec& op : l.operators) {
            w.array_table("lifters.operators");
            w.key("type", quote(name_of(op.type)));
            if (op.type != ProfileOpType::reverse) w.key("height", real(op.height));
        }
        for (const LifterKindSpec& k : l.kinds) {
            w.array_table("lifters.kinds");
            if (k.from)
                w.key("from", quote(k.from->file.string() + ":" +
                                    (k.from->step ? fmt::format("{}", *k.from->step) : "last")));
            if (k.profile) w.key("profile", quote(k.profile->string()));
            if (k.height_grid) w.key("height_grid", quote(k.height_grid->string()));
            for (const ProfileOpSpec& op : k.operators) {
                w.array_table("lifters.kinds.operators");
                w.key("type", quote(name_of(op.type)));
                if (op.type != ProfileOpType::reverse) w.key("height", real(op.height));
            }
        }
    }
    if (c.charge) {
        const ChargeSpec& ch = *c.charge;
        w.table("charge");
        if (ch.filling) {
            w.key("filling", real(*ch.filling));
            w.key("porosity", real(ch.porosity));
            w.key("hold_filling", boolean(ch.hold_filling));
        }
        if (ch.count) w.key("count", fmt::format("{}", *ch.count));
        w.key("material", quote(ch.material));
        w.key("seed", fmt::format("{}", ch.seed));
        w.key("fraction_by", quote(name_of(ch.fraction_by)));
        for (const SizeClassSpec& s : ch.sizes) {
            w.array_table("charge.sizes");
            w.key("diameter", real(s.diameter));
            w.key("fraction", real(s.fraction));
        }
    }
    if (c.run) {
        w.table("run");
        w.key("settle_revolutions", real(c.run->settle_revolutions));
        w.key("record_revolutions", real(c.run->record_revolutions));
    }
    if (c.wear) {
        const WearSpec& we = *c.wear;
        w.table("wear");
        w.key("steps", fmt::format("{}", we.steps));
        if (we.scaling != WearScaling::law) {
            w.key("a_impact", real(we.a_impact));
            w.key("a_abrasion", real(we.a_abrasion));
        } else if (we.time == WearTime::fixed) {
            w.key("hours_per_step", real(we.hours_per_step));
        } else {
            w.key("max_depth_per_step", real(we.max_depth_per_step));
        }
        switch (we.scaling) {
        case WearScaling::law:
            break; // [wear.law] below
        case WearScaling::rate:
            w.key("rate", real(we.rate));
            break;
        case WearScaling::real_time:
            w.key("rate_real", real(we.rate_real));
            w.key("real_time", real(we.real_time));
            break;
        case WearScaling::target_area_fraction:
            w.key("target_area_fraction", real(we.target_fraction));
            break;
        case WearScaling::target_volume_fraction:
            w.key("target_volume_fraction", real(we.target_fraction));
            break;
        }
        w.key("y_min", real(we.y_min));
        w.key("energies", quote(name_of(we.energies)));
        if (we.energies == WearEnergies::surrogate)
            w.key("surrogate", quote(we.surrogate.string()));
        w.key("fixed_nodes", quote(name_of(we.fixed_nodes)));
        w.key("require_convergence", boolean(we.require_convergence));
        if (we.law) { // inline, as read (the file's name is in the provenance's case text)
            const WearLaw& l = *we.law;
            w.table("wear.law");
            w.key("material", quote(l.material));
            w.key("W", real(l.W));
            w.key("W_unit", quote("m^3/J"));
            w.key("a_impact", real(l.a_impact));
            w.key("a_abrasion", real(l.a_abrasion));
            if (!l.cal_measured.empty()) {
                w.table("wear.law.calibration");
                w.key("case", quote(l.cal_case));
                w.key("measured", quote(l.cal_measured));
                w.key("value", real(l.cal_value));
                w.key("life_hours", real(l.cal_life_hours));
                w.key("date", quote(l.cal_date));
                w.key("commit", quote(l.cal_commit));
                w.key("trial_W", real(l.cal_trial_W));
                w.key("trial_hours", real(l.cal_trial_hours));
            }
        }
        if (we.life.any()) {
            w.table("wear.life");
            const LifeSpec& l = we.life;
            const std::pair<const char*, Real> keys[] = {
                {"max_height", l.max_height},       {"min_thickness", l.min_thickness},
                {"power_drop", l.power_drop},       {"shoulder_drop", l.shoulder_drop},
                {"area_fraction", l.area_fraction}, {"volume_fraction", l.volume_fraction}};
            for (const auto& [k, v] : keys)
                if (!std::isnan(v)) w.key(k, real(v));
        }
        const ObjectiveSpec& o = we.objective;
        w.table("wear.objective");
        w.key("lambda", real(o.lambda));
        w.key("alpha", real(o.alpha));
        w.key("beta", real(o.beta));
        w.key("delta", real(o.delta));
        w.key("axial_smoothing", real(o.axial_smoothing));
        w.key("gamma", real(o.gamma));
        w.key("coplanarity", quote(name_of(o.coplanarity)));
        if (o.coplanarity == Coplanarity::penalty)
            w.key("coplanarity_weight", real(o.coplanarity_weight));
        w.key("negative_wear", quote(name_of(o.negative_wear)));
        w.key("conserve_volume", boolean(o.conserve_volume));
        if (!o.tao_options.empty()) w.key("tao_options", quote(o.tao_options));
        if (!o.tao.empty()) {
            w.table("wear.objective.tao");
            for (const auto& [k, v] : o.tao) w.key(quote(k), quote(v));
        }
    }

    const OutputSpec& o = c.output;
    w.table("output");
    w.key("file", quote(o.file.string()));
    w.key("trajectory_every", fmt::format("{}", o.trajectory_every));
    w.key("checkpoint_every", fmt::format("{}", o.checkpoint_every));
    w.key("timeseries_every", fmt::format("{}", o.timeseries_every));
    w.key("xdmf", boolean(o.xdmf));
    w.key("ball_energies", boolean(o.ball_energies));
    w.key("progress_interval", real(o.progress_interval));
    w.key("force_threshold", real(o.force_threshold));
    w.key("blocks", fmt::format("{}", o.blocks));
    w.table("output.spectra");
    w.key("enabled", boolean(o.spectra));
    w.key("bins", fmt::format("{}", o.spectra_bins));
    w.key("e_min", real(o.spectra_e_min));
    w.key("e_max", real(o.spectra_e_max));
    w.table("output.pdp");
    w.key("enabled", boolean(o.pdp));
    w.key("nx", fmt::format("{}", o.pdp_nx));
    w.key("ny", fmt::format("{}", o.pdp_ny));
    w.key("every", fmt::format("{}", o.pdp_every));
    w.table("output.kinematics");
    w.key("sector_from_deg", real(o.kinematics_from_deg));
    w.key("sector_to_deg", real(o.kinematics_to_deg));
    w.table("output.trace");
    std::string ids;
    for (const auto id : o.trace_ids) ids += (ids.empty() ? "" : ", ") + fmt::format("{}", id);
    w.key("ids", "[" + ids + "]");
    w.key("every", fmt::format("{}", o.trace_every));
    return w.take();
}

} // namespace mw::io
