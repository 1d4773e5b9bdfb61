/// \file
/// TOML case loader: parse, apply `--set` overrides, reject unknown keys, read typed values with
/// range checks, then cross-check the case as a whole. See docs/case-reference.md.
#include "millwear/io/case.hpp"

#include "millwear/charge/charge.hpp"
#include "millwear/core/ball.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <utility>

namespace mw::io {
namespace fs = std::filesystem;

namespace {

constexpr Real inf = std::numeric_limits<Real>::infinity();

// Every key pattern the loader reads. "*" = an array index (or, under wear.objective.tao, any
// option name). Keep in step with docs/case-reference.md (a test checks every entry is there).
constexpr std::string_view schema[] = {
    "title",
    "scene.gravity",
    "scene.dt",
    "scene.dt_fraction",
    "scene.skin",
    "scene.balance",
    "scene.duration",
    "scene.steps",
    "contact.model",
    "contact.tensile",
    "contact.linear.k_n",
    "contact.linear.k_t",
    "contact.linear.tangential_damping_ratio",
    "contact.smooth_fold_deg",
    "materials.*.name",
    "materials.*.density",
    "materials.*.youngs_modulus",
    "materials.*.poisson_ratio",
    "interactions.*.pair",
    "interactions.*.friction",
    "interactions.*.restitution",
    "particles.*.position",
    "particles.*.velocity",
    "particles.*.angular_velocity",
    "particles.*.radius",
    "particles.*.material",
    "walls.*.type",
    "walls.*.point",
    "walls.*.normal",
    "walls.*.file",
    "walls.*.scale",
    "walls.*.offset",
    "walls.*.material",
    "output.file",
    "output.trajectory_every",
    "output.checkpoint_every",
    "output.timeseries_every",
    "output.xdmf",
    "output.progress_interval",
    "output.force_threshold",
    "output.ball_energies",
    "output.spectra.enabled",
    "output.spectra.bins",
    "output.spectra.e_min",
    "output.spectra.e_max",
    "output.pdp.enabled",
    "output.pdp.nx",
    "output.pdp.ny",
    "output.pdp.every",
    "output.kinematics.sector_from_deg",
    "output.kinematics.sector_to_deg",
    "output.blocks",
    "output.trace.ids",
    "output.trace.every",
    "mill.diameter",
    "mill.length",
    "mill.material",
    "mill.end_wall_material",
    "mill.speed.fraction_critical",
    "mill.speed.rpm",
    "mill.speed.critical_diameter",
    "lifters.count",
    "lifters.profile",
    "lifters.height_grid",
    "lifters.from",
    "lifters.operators.*.type",
    "lifters.operators.*.height",
    "lifters.shape.type",
    "lifters.shape.width",
    "lifters.shape.height",
    "lifters.shape.front_angle_deg",
    "lifters.shape.back_angle_deg",
    "lifters.segments",
    "lifters.cell_spacing",
    "lifters.axial_segments",
    "lifters.discretisation",
    "lifters.pivot",
    "lifters.material",
    "lifters.angle_offset_deg",
    "lifters.pattern",
    "lifters.kinds.*.profile",
    "lifters.kinds.*.height_grid",
    "lifters.kinds.*.from",
    "lifters.kinds.*.operators.*.type",
    "lifters.kinds.*.operators.*.height",
    "charge.filling",
    "charge.porosity",
    "charge.count",
    "charge.material",
    "charge.fraction_by",
    "charge.sizes.*.diameter",
    "charge.sizes.*.fraction",
    "charge.seed",
    "charge.hold_filling",
    "run.settle_revolutions",
    "run.record_revolutions",
    "wear.steps",
    "wear.a_impact",
    "wear.a_abrasion",
    "wear.rate",
    "wear.rate_real",
    "wear.real_time",
    "wear.target_area_fraction",
    "wear.target_volume_fraction",
    "wear.law",
    "wear.law.material",
    "wear.law.W",
    "wear.law.W_unit",
    "wear.law.a_impact",
    "wear.law.a_abrasion",
    "wear.law.calibration.case",
    "wear.law.calibration.measured",
    "wear.law.calibration.value",
    "wear.law.calibration.life_hours",
    "wear.law.calibration.date",
    "wear.law.calibration.commit",
    "wear.law.calibration.trial_W",
    "wear.law.calibration.trial_hours",
    "wear.hours_per_step",
    "wear.max_depth_per_step",
    "wear.life.max_height",
    "wear.life.min_thickness",
    "wear.life.power_drop",
    "wear.life.shoulder_drop",
    "wear.life.area_fraction",
    "wear.life.volume_fraction",
    "wear.y_min",
    "wear.energies",
    "wear.surrogate",
    "wear.fixed_nodes",
    "wear.require_convergence",
    "wear.objective.lambda",
    "wear.objective.alpha",
    "wear.objective.beta",
    "wear.objective.delta",
    "wear.objective.axial_smoothing",
    "wear.objective.gamma",
    "wear.objective.coplanarity",
    "wear.objective.coplanarity_weight",
    "wear.objective.negative_wear",
    "wear.objective.conserve_volume",
    "wear.objective.tao_options",
    "wear.objective.tao.*",
};

// ---------------------------------------------------------------------------------------------
// Small helpers

bool valid_key_name(std::string_view k) {
    if (k.empty() || k.size() > 64) return false;
    return std::all_of(k.begin(), k.end(), [](char ch) {
        return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
               ch == '_' || ch == '-';
    });
}

bool is_index(std::string_view k) {
    return !k.empty() && k.size() < 10 &&
           std::all_of(k.begin(), k.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diag = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
            diag = up;
        }
    }
    return row[b.size()];
}

std::string parent_of(std::string_view p) {
    const auto dot = p.rfind('.');
    return dot == std::string_view::npos ? std::string() : std::string(p.substr(0, dot));
}

std::string last_of(std::string_view p) {
    const auto dot = p.rfind('.');
    return std::string(dot == std::string_view::npos ? p : p.substr(dot + 1));
}

std::string join(std::string_view a, std::string_view b) {
    return a.empty() ? std::string(b) : fmt::format("{}.{}", a, b);
}

std::string num(Real v) {
    return fmt::format("{}", v);
}
/// Computed values: 6 significant digits.
std::string numg(Real v) {
    return fmt::format("{:.6g}", v);
}

/// Short description of a node for "got ..." messages.
std::string describe(const toml::node& n) {
    if (const auto* s = n.as_string()) {
        std::string v = s->get();
        if (v.size() > 40) v = v.substr(0, 40) + "...";
        return fmt::format("string \"{}\"", v);
    }
    if (const auto* i = n.as_integer()) return fmt::format("{}", i->get());
    if (const auto* f = n.as_floating_point()) return num(f->get());
    if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
    if (n.is_array()) return "an array";
    if (n.is_table()) return "a table";
    return "a date/time";
}

std::int64_t line_of(const toml::node* n) {
    return n ? static_cast<std::int64_t>(n->source().begin.line) : 0;
}

/// Allowed interval of a real number, printed as "(0, 0.6]" or "> 0".
struct Range {
    Real lo = -inf, hi = inf;
    bool lo_closed = false, hi_closed = false;

    bool contains(Real v) const {
        if (!std::isfinite(v)) return false;
        const bool lo_ok = lo_closed ? v >= lo : v > lo;
        const bool hi_ok = hi_closed ? v <= hi : v < hi;
        return lo_ok && hi_ok;
    }
    std::string text() const {
        if (hi == inf && lo == -inf) return "finite";
        if (hi == inf) return fmt::format("{} {}", lo_closed ? ">=" : ">", num(lo));
        return fmt::format("in {}{}, {}{}", lo_closed ? '[' : '(', num(lo), num(hi),
                           hi_closed ? ']' : ')');
    }
};
constexpr Range positive{0.0, inf, false, false};
constexpr Range non_negative{0.0, inf, true, false};
constexpr Range open_unit{0.0, 1.0, false, false};
constexpr Range unit_excl_zero{0.0, 1.0, false, true};

// toml++ 3.3 reaches __builtin_unreachable (undefined behaviour, found by tests/fuzz) when it asks
// whether some non-ASCII characters (e.g. U+00A7, U+00E9, U+2E80, U+FB10) are whitespace, which it
// does while scanning any token, not only inside strings. We never show it such a character: every
// code point in [U+00A1, U+FEFE] that toml++ does not treat specially is replaced by U+F0000 + c
// (plane 15, private use; toml++ handles it like any other non-ASCII character) before parsing,
// and mapped back in every string afterwards. The lines of the text do not change.

constexpr char32_t shield_base = 0xF0000;

bool toml_special_code_point(char32_t c) {
    return c == 0x1680 || c == 0x180E || (c >= 0x2000 && c <= 0x200B) || c == 0x2028 ||
           c == 0x2029 || c == 0x202F || c == 0x205F || c == 0x2060 || c == 0x3000 || c == 0xFEFF;
}

void append_utf8(std::string& out, char32_t c) {
    const auto u = static_cast<std::uint32_t>(c);
    if (u < 0x80) {
        out += static_cast<char>(u);
    } else if (u < 0x800) {
        out += static_cast<char>(0xC0 | (u >> 6));
        out += static_cast<char>(0x80 | (u & 0x3F));
    } else if (u < 0x10000) {
        out += static_cast<char>(0xE0 | (u >> 12));
        out += static_cast<char>(0x80 | ((u >> 6) & 0x3F));
        out += static_cast<char>(0x80 | (u & 0x3F));
    } else {
        out += static_cast<char>(0xF0 | (u >> 18));
        out += static_cast<char>(0x80 | ((u >> 12) & 0x3F));
        out += static_cast<char>(0x80 | ((u >> 6) & 0x3F));
        out += static_cast<char>(0x80 | (u & 0x3F));
    }
}

std::uint32_t byte(std::string_view s, std::size_t i) {
    return i < s.size() ? static_cast<unsigned char>(s[i]) : 0u;
}
bool continuation(std::string_view s, std::size_t i) {
    return (byte(s, i) & 0xC0) == 0x80;
}

/// The text with the characters toml++ mishandles moved to plane 15. Returns the 1-based line
/// of a plane-15 character already in the text in `bad_line` (0 if none): those are refused.
std::string shield(std::string_view s, std::int64_t& bad_line) {
    std::string out;
    out.reserve(s.size() + s.size() / 4);
    std::int64_t line = 1;
    bad_line = 0;
    for (std::size_t i = 0; i < s.size();) {
        const std::uint32_t b0 = byte(s, i);
        if (b0 == '\n') ++line;
        char32_t c = 0;
        std::size_t len = 0;
        if (b0 >= 0xC2 && b0 <= 0xDF && continuation(s, i + 1)) {
            c = ((b0 & 0x1F) << 6) | (byte(s, i + 1) & 0x3F);
            len = 2;
        } else if (b0 >= 0xE0 && b0 <= 0xEF && continuation(s, i + 1) && continuation(s, i + 2)) {
            c = ((b0 & 0x0F) << 12) | ((byte(s, i + 1) & 0x3F) << 6) | (byte(s, i + 2) & 0x3F);
            len = 3;
        } else if (b0 == 0xF3 && byte(s, i + 1) >= 0xB0 && byte(s, i + 1) <= 0xBF) {
            if (bad_line == 0) bad_line = line;
        }
        if (len != 0 && c >= 0xA1 && c <= 0xFEFE && !(c >= 0xD800 && c <= 0xDFFF) &&
            (len == 2 || c >= 0x800) && !toml_special_code_point(c)) {
            append_utf8(out, shield_base + c);
            i += len;
        } else {
            out += s[i];
            ++i;
        }
    }
    return out;
}

/// Inverse of shield() on one string.
std::string unshield(std::string_view s) {
    if (s.find('\xF3') == std::string_view::npos) return std::string(s);
    std::string out;
    out.reserve(s.size());
    for (std::size_t i = 0; i < s.size();) {
        if (byte(s, i) == 0xF3 && byte(s, i + 1) >= 0xB0 && byte(s, i + 1) <= 0xBF &&
            continuation(s, i + 2) && continuation(s, i + 3)) {
            const char32_t cp = ((byte(s, i) & 0x07) << 18) | ((byte(s, i + 1) & 0x3F) << 12) |
                                ((byte(s, i + 2) & 0x3F) << 6) | (byte(s, i + 3) & 0x3F);
            append_utf8(out, cp - shield_base);
            i += 4;
        } else {
            out += s[i];
            ++i;
        }
    }
    return out;
}

/// unshield() every string value of a parsed tree (keys with such characters are refused later).
void unshield_tree(toml::node& n) {
    if (auto* t = n.as_table()) {
        for (auto&& [k, v] : *t) unshield_tree(v);
    } else if (auto* a = n.as_array()) {
        for (auto& e : *a) unshield_tree(e);
    } else if (auto* s = n.as_string()) {
        s->get() = unshield(s->get());
    }
}

/// Line (1-based) of the first non-ASCII byte outside a comment or a string, 0 if none.
/// TOML allows non-ASCII text only in comments and strings, so such a byte is always a syntax
/// error; we report it ourselves because toml++ 3.3 reaches __builtin_unreachable (undefined
/// behaviour, found by tests/fuzz) when it tests e.g. U+00A7 for whitespace outside a string.
std::int64_t stray_non_ascii_line(std::string_view s) {
    enum class St { normal, comment, basic, literal, ml_basic, ml_literal } st = St::normal;
    std::int64_t line = 1;
    auto starts = [&](std::size_t i, std::string_view w) { return s.substr(i, w.size()) == w; };
    for (std::size_t i = 0; i < s.size(); ++i) {
        const char ch = s[i];
        if (ch == '\n') {
            ++line;
            if (st == St::comment || st == St::basic || st == St::literal) st = St::normal;
            continue;
        }
        switch (st) {
        case St::normal:
            if (static_cast<unsigned char>(ch) >= 0x80) return line;
            if (ch == '#') {
                st = St::comment;
            } else if (starts(i, "\"\"\"")) {
                st = St::ml_basic;
                i += 2;
            } else if (starts(i, "'''")) {
                st = St::ml_literal;
                i += 2;
            } else if (ch == '"') {
                st = St::basic;
            } else if (ch == '\'') {
                st = St::literal;
            }
            break;
        case St::comment:
            break;
        case St::basic:
            if (ch == '\\' && i + 1 < s.size() && s[i + 1] != '\n')
                ++i;
            else if (ch == '"')
                st = St::normal;
            break;
        case St::literal:
            if (ch == '\'') st = St::normal;
            break;
        case St::ml_basic:
        case St::ml_literal: {
            const char q = st == St::ml_basic ? '"' : '\'';
            if (st == St::ml_basic && ch == '\\' && i + 1 < s.size()) {
                if (s[i + 1] == '\n') ++line;
                ++i;
            } else if (ch == q && i + 2 < s.size() && s[i + 1] == q && s[i + 2] == q) {
                i += 2;
                // up to two more quotes belong to the string's content
                for (int extra = 0; extra < 2 && i + 1 < s.size() && s[i + 1] == q; ++extra) ++i;
                st = St::normal;
            }
            break;
        }
        }
    }
    return 0;
}

// ---------------------------------------------------------------------------------------------
// Context: file name, overridden paths, base folder

class Ctx {
public:
    std::string file;
    fs::path base;
    std::vector<std::string> overridden; // dotted paths set by --set

    bool from_set(std::string_view path) const {
        for (const auto& o : overridden)
            if (path == o ||
                (path.size() > o.size() && path.substr(0, o.size()) == o && path[o.size()] == '.'))
                return true;
        return false;
    }
    [[noreturn]] void fail(const std::string& key, const toml::node* n, std::string why,
                           std::int64_t fallback_line = 0) const {
        if (from_set(key))
            throw InputError(file, unshield(key), unshield(why) + " (from --set)", 0);
        const std::int64_t ln = line_of(n);
        throw InputError(file, unshield(key), unshield(why), ln > 0 ? ln : fallback_line);
    }
};

/// A view of one TOML table with its dotted path; typed, range-checked getters.
class Tab {
public:
    Tab(const Ctx& c, const toml::table& t, std::string path)
        : c_(&c)
        , t_(&t)
        , path_(std::move(path)) {}

    const std::string& path() const { return path_; }
    std::string key(std::string_view k) const { return join(path_, k); }
    const toml::node* node(std::string_view k) const { return t_->get(k); }
    bool has(std::string_view k) const { return node(k) != nullptr; }
    std::int64_t line() const { return c_->from_set(path_) ? 0 : line_of(t_); }
    const Ctx& ctx() const { return *c_; }

    [[noreturn]] void fail(std::string_view k, std::string why) const {
        c_->fail(key(k), node(k), std::move(why), line());
    }
    [[noreturn]] void missing(std::string_view k, std::string_view what) const {
        c_->fail(key(k), nullptr, fmt::format("missing (required): {}", what), line());
    }
    /// Which of several mutually exclusive keys to name in the error: the last one given by
    /// --set if any, else the last one present.
    std::string_view conflict(std::initializer_list<std::string_view> keys) const {
        std::string_view last, last_set;
        for (std::string_view k : keys) {
            if (!has(k)) continue;
            last = k;
            if (c_->from_set(key(k))) last_set = k;
        }
        return last_set.empty() ? last : last_set;
    }
    void forbid(std::string_view k, std::string_view why) const {
        if (has(k)) fail(k, fmt::format("not allowed here: {}", why));
    }

    std::optional<Real> opt_real(std::string_view k, Range r) const {
        const toml::node* n = node(k);
        if (!n) return std::nullopt;
        Real v = 0;
        if (const auto* i = n->as_integer())
            v = static_cast<Real>(i->get());
        else if (const auto* f = n->as_floating_point())
            v = f->get();
        else
            fail(k, fmt::format("must be a number ({}), got {}", r.text(), describe(*n)));
        if (!r.contains(v)) fail(k, fmt::format("must be {}, got {}", r.text(), num(v)));
        return v;
    }
    Real real(std::string_view k, Range r) const {
        if (auto v = opt_real(k, r)) return *v;
        missing(k, fmt::format("a number {}", r.text()));
    }
    Real real_or(std::string_view k, Real def, Range r) const {
        return opt_real(k, r).value_or(def);
    }

    std::optional<std::int64_t> opt_int(std::string_view k, std::int64_t lo,
                                        std::int64_t hi) const {
        const toml::node* n = node(k);
        if (!n) return std::nullopt;
        const auto* i = n->as_integer();
        if (!i)
            fail(k, fmt::format("must be an integer in [{}, {}], got {}", lo, hi, describe(*n)));
        const std::int64_t v = i->get();
        if (v < lo || v > hi) fail(k, fmt::format("must be in [{}, {}], got {}", lo, hi, v));
        return v;
    }
    std::int64_t integer(std::string_view k, std::int64_t lo, std::int64_t hi) const {
        if (auto v = opt_int(k, lo, hi)) return *v;
        missing(k, fmt::format("an integer in [{}, {}]", lo, hi));
    }
    std::int64_t int_or(std::string_view k, std::int64_t def, std::int64_t lo,
                        std::int64_t hi) const {
        return opt_int(k, lo, hi).value_or(def);
    }

    std::optional<std::string> opt_str(std::string_view k) const {
        const toml::node* n = node(k);
        if (!n) return std::nullopt;
        const auto* s = n->as_string();
        if (!s) fail(k, fmt::format("must be a string, got {}", describe(*n)));
        if (s->get().empty()) fail(k, "must be a non-empty string");
        return s->get();
    }
    std::string str(std::string_view k) const {
        if (auto v = opt_str(k)) return *v;
        missing(k, "a string");
    }

    bool bool_or(std::string_view k, bool def) const {
        const toml::node* n = node(k);
        if (!n) return def;
        const auto* b = n->as_boolean();
        if (!b) fail(k, fmt::format("must be true or false, got {}", describe(*n)));
        return b->get();
    }

    template <class E>
    E choice(std::string_view k, E def,
             std::initializer_list<std::pair<std::string_view, E>> options) const {
        const auto v = opt_str(k);
        if (!v) return def;
        std::string allowed;
        for (const auto& [name, e] : options) {
            if (*v == name) return e;
            allowed += (allowed.empty() ? "\"" : ", \"") + std::string(name) + "\"";
        }
        fail(k, fmt::format("must be one of {}, got \"{}\"", allowed, *v));
    }

    /// Fixed-length array of finite numbers.
    template <std::size_t N>
    std::optional<std::array<Real, N>> opt_reals(std::string_view k) const {
        const toml::node* n = node(k);
        if (!n) return std::nullopt;
        const auto* a = n->as_array();
        if (!a || a->size() != N)
            fail(k, fmt::format("must be an array of {} numbers, got {}", N,
                                a ? fmt::format("{} elements", a->size()) : describe(*n)));
        std::array<Real, N> out{};
        for (std::size_t i = 0; i < N; ++i) {
            const toml::node& e = (*a)[i];
            if (const auto* iv = e.as_integer())
                out[i] = static_cast<Real>(iv->get());
            else if (const auto* fv = e.as_floating_point())
                out[i] = fv->get();
            else
                fail(k, fmt::format("element {} must be a number, got {}", i, describe(e)));
            if (!std::isfinite(out[i])) fail(k, fmt::format("element {} must be finite", i));
        }
        return out;
    }
    Real3 vec3_or(std::string_view k, Real3 def) const { return opt_reals<3>(k).value_or(def); }
    Real3 vec3(std::string_view k) const {
        if (auto v = opt_reals<3>(k)) return *v;
        missing(k, "an array of 3 numbers");
    }

    std::optional<Tab> sub(std::string_view k) const {
        const toml::node* n = node(k);
        if (!n) return std::nullopt;
        const auto* t = n->as_table();
        if (!t) fail(k, fmt::format("must be a table, got {}", describe(*n)));
        return Tab(*c_, *t, key(k));
    }
    Tab req_sub(std::string_view k, std::string_view what) const {
        if (auto s = sub(k)) return *s;
        missing(k, what);
    }

    /// Array of tables ([[k]]), each element with the path "k.i".
    std::vector<Tab> tables(std::string_view k) const {
        std::vector<Tab> out;
        const toml::node* n = node(k);
        if (!n) return out;
        const auto* a = n->as_array();
        if (!a)
            fail(k,
                 fmt::format("must be an array of tables ([[{}]]), got {}", key(k), describe(*n)));
        for (std::size_t i = 0; i < a->size(); ++i) {
            const auto* t = a->get(i)->as_table();
            if (!t)
                c_->fail(fmt::format("{}.{}", key(k), i), a->get(i),
                         fmt::format("must be a table, got {}", describe(*a->get(i))), line());
            out.emplace_back(*c_, *t, fmt::format("{}.{}", key(k), i));
        }
        return out;
    }

    /// A file name, resolved against the case folder; must exist and be a regular file.
    std::optional<fs::path> opt_file(std::string_view k) const {
        const auto s = opt_str(k);
        if (!s) return std::nullopt;
        fs::path p(*s);
        if (p.is_relative()) p = c_->base / p;
        std::error_code ec;
        if (!fs::is_regular_file(p, ec))
            fail(k, fmt::format("file \"{}\" does not exist (relative paths are relative to the "
                                "case file's folder)",
                                p.string()));
        return p;
    }

private:
    const Ctx* c_;
    const toml::table* t_;
    std::string path_;
};

// ---------------------------------------------------------------------------------------------
// Unknown keys

bool schema_has(std::string_view pattern) {
    return std::find(std::begin(schema), std::end(schema), pattern) != std::end(schema);
}
bool schema_has_table(std::string_view pattern) {
    const std::string prefix = std::string(pattern) + ".";
    return std::any_of(std::begin(schema), std::end(schema), [&](std::string_view s) {
        return s.substr(0, std::min(s.size(), prefix.size())) == prefix;
    });
}

std::string suggestion(const std::string& pattern) {
    const std::string parent = parent_of(pattern);
    const std::string leaf = last_of(pattern);
    std::string best;
    std::size_t best_d = std::numeric_limits<std::size_t>::max();
    std::set<std::string> siblings;
    for (std::string_view s : schema) {
        // candidates: known keys (or sub-tables) directly under the same parent
        std::string_view rest = s;
        if (!parent.empty()) {
            if (s.size() <= parent.size() + 1 || s.substr(0, parent.size()) != parent ||
                s[parent.size()] != '.')
                continue;
            rest = s.substr(parent.size() + 1);
        }
        const std::string name(rest.substr(0, rest.find('.')));
        if (name == "*") continue;
        siblings.insert(name);
        const std::size_t d = edit_distance(leaf, name);
        if (d < best_d) best_d = d, best = name;
    }
    if (!best.empty() && best_d <= std::max<std::size_t>(2, leaf.size() / 3))
        return fmt::format("unknown key; did you mean \"{}\"?", join(parent, best));
    std::string list;
    for (const auto& s : siblings) list += (list.empty() ? "" : ", ") + s;
    if (list.empty()) return "unknown key";
    return fmt::format("unknown key; the keys allowed {} are: {}",
                       parent.empty() ? "at the top level" : "in [" + parent + "]", list);
}

void check_keys(const Ctx& c, const toml::table& t, const std::string& path,
                const std::string& pattern) {
    for (const auto& [k, v] : t) {
        const std::string name(k.str());
        const std::string p = join(path, name);
        if (!valid_key_name(name))
            c.fail(p, &v, "key names may only use letters, digits, '_' and '-'");
        if (pattern == "wear.objective.tao") {
            if (v.is_table() || v.is_array())
                c.fail(p, &v, "a TAO option value must be a string, number or boolean");
            continue;
        }
        const std::string q = join(pattern, name);
        if (const auto* sub = v.as_table()) {
            if (!schema_has_table(q)) c.fail(p, &v, suggestion(q));
            if (schema_has_table(q + ".*") && q != "wear.objective.tao")
                c.fail(p, &v, fmt::format("must be an array of tables ([[{}]]), got a table", q));
            check_keys(c, *sub, p, q);
        } else if (const auto* arr = v.as_array(); arr && !schema_has(q)) {
            if (!schema_has_table(q + ".*")) c.fail(p, &v, suggestion(q));
            for (std::size_t i = 0; i < arr->size(); ++i) {
                const toml::node* e = arr->get(i);
                if (const auto* et = e->as_table())
                    check_keys(c, *et, fmt::format("{}.{}", p, i), q + ".*");
                // non-table elements are reported by the typed reader
            }
        } else if (!schema_has(q)) {
            c.fail(p, &v,
                   schema_has_table(q)
                       ? fmt::format("must be a table ([{}]), got {}", q, describe(v))
                       : suggestion(q));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Overrides

toml::table parse_value_table(const std::string& value) {
    // A TOML value if the text is one ("0.3", "true", "\"x\"", "[1, 2]", "{ a = 1 }"),
    // otherwise the text itself as a string ("shell", "profile.csv").
    std::int64_t bad = 0;
    const std::string shielded = shield(value, bad);
    if (stray_non_ascii_line(value) == 0 && bad == 0) {
        try {
            toml::table t = toml::parse("v = " + shielded);
            if (t.size() == 1 && t.contains("v")) {
                unshield_tree(t);
                return t;
            }
        } catch (const toml::parse_error&) {
        }
    }
    toml::table t;
    t.insert("v", value);
    return t;
}

/// Keys that exclude each other: setting one with --set removes the others from the file's table,
/// so `--set charge.count=300` works on a case that gives charge.filling (sweeps need this).
std::vector<std::string_view> excluded_by(std::string_view key) {
    static const std::vector<std::vector<std::string_view>> groups = {
        {"scene.dt", "scene.dt_fraction"},
        {"scene.duration", "scene.steps"},
        {"charge.filling", "charge.count"},
        {"mill.speed.fraction_critical", "mill.speed.rpm"},
        {"lifters.profile", "lifters.shape", "lifters.height_grid", "lifters.from"},
        {"wear.rate", "wear.rate_real", "wear.target_area_fraction", "wear.target_volume_fraction",
         "wear.law"},
        {"wear.hours_per_step", "wear.max_depth_per_step"},
    };
    std::vector<std::string_view> out;
    for (const auto& g : groups)
        if (std::find(g.begin(), g.end(), key) != g.end())
            for (auto k : g)
                if (k != key) out.push_back(k);
    if (key == "charge.count") { // only used with filling
        out.push_back("charge.porosity");
        out.push_back("charge.hold_filling");
    }
    if (key == "lifters.from") { // the stored wear step defines the wear cells
        out.push_back("lifters.segments");
        out.push_back("lifters.axial_segments");
        out.push_back("lifters.cell_spacing");
    }
    if (key == "wear.rate_real")
        out = {"wear.rate", "wear.target_area_fraction", "wear.target_volume_fraction", "wear.law"};
    if (key == "wear.law") { // the law gives the weights, and real time replaces real_time
        out.push_back("wear.a_impact");
        out.push_back("wear.a_abrasion");
        out.push_back("wear.real_time");
    }
    return out;
}

void apply_override(toml::table& root, const Override& o, Ctx& ctx) {
    const std::string& key = o.key;
    std::vector<std::string> parts;
    for (std::size_t pos = 0;;) {
        const auto dot = key.find('.', pos);
        parts.push_back(key.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos));
        if (dot == std::string::npos) break;
        pos = dot + 1;
    }
    toml::table vt = parse_value_table(o.value);
    toml::node* node = &root;
    std::string path;
    for (std::size_t i = 0; i < parts.size(); ++i) {
        const std::string& part = parts[i];
        const bool last = i + 1 == parts.size();
        const std::string here = join(path, part);
        if (auto* t = node->as_table()) {
            if (last) {
                t->insert_or_assign(part, std::move(*vt.get("v")));
                for (std::string_view other : excluded_by(here)) {
                    const std::string_view name = other.substr(other.rfind('.') + 1);
                    if (other.substr(0, other.rfind('.')) == path) t->erase(name);
                }
            } else if (toml::node* child = t->get(part)) {
                node = child;
            } else {
                // an index next (`lifters.operators.0.type`) makes an array of tables
                if (is_index(parts[i + 1]))
                    t->insert(part, toml::array{});
                else
                    t->insert(part, toml::table{});
                node = t->get(part);
                ctx.overridden.push_back(here); // a table or array created by --set
            }
        } else if (auto* a = node->as_array()) {
            if (!is_index(part))
                throw InputError("--set", key,
                                 fmt::format("{} is an array: \"{}\" must be an element index "
                                             "0..{}",
                                             path, part, a->size()));
            const std::size_t idx = std::stoul(part);
            if (idx > a->size() ||
                (idx == a->size() &&
                 !(last ? vt.get("v")->is_table() : a->empty() || a->get(0)->is_table())))
                throw InputError("--set", key,
                                 fmt::format("{} has {} elements: index {} is out of range", path,
                                             a->size(), idx));
            if (idx == a->size()) { // append an array-of-tables element
                a->push_back(toml::table{});
                if (!last) ctx.overridden.push_back(here);
            }
            if (last)
                a->replace(a->begin() + static_cast<std::ptrdiff_t>(idx), std::move(*vt.get("v")));
            else
                node = a->get(idx);
        } else {
            throw InputError("--set", key,
                             fmt::format("{} is a value, not a table or array", path));
        }
        path = here;
    }
    // an inline law's key replaces the other W settings of [wear] as wear.law would
    if (key.rfind("wear.law.", 0) == 0)
        if (auto* w = root["wear"].as_table())
            for (std::string_view other : excluded_by("wear.law"))
                if (other.substr(0, other.rfind('.')) == "wear")
                    w->erase(other.substr(other.rfind('.') + 1));
    ctx.overridden.push_back(key);
}

// ---------------------------------------------------------------------------------------------
// Readers, one per table

SceneSpec read_scene(const std::optional<Tab>& t, CaseKind kind, const Tab& root) {
    SceneSpec s;
    if (!t) {
        if (kind == CaseKind::scene)
            root.missing("scene", "a generic scene needs [scene] with duration or steps");
        return s;
    }
    s.gravity = t->vec3_or("gravity", s.gravity);
    s.dt = t->opt_real("dt", positive);
    if (auto f = t->opt_real("dt_fraction", Range{0.0, 0.5, false, true})) {
        if (s.dt) t->fail("dt_fraction", "give either scene.dt or scene.dt_fraction, not both");
        s.dt_fraction = *f;
    }
    s.skin = t->real_or("skin", s.skin, Range{0.0, 4.0, false, true});
    s.balance = t->choice("balance", s.balance,
                          {{"count", SlabBalance::count}, {"time", SlabBalance::time}});
    s.duration = t->opt_real("duration", positive);
    s.steps = t->opt_int("steps", 1, std::int64_t{1} << 50);
    if (kind == CaseKind::mill) {
        t->forbid("duration", "a mill case runs for run.settle_revolutions + "
                              "run.record_revolutions");
        t->forbid("steps", "a mill case runs for run.settle_revolutions + run.record_revolutions");
    } else {
        if (s.duration && s.steps)
            t->fail("steps", "give either scene.duration or scene.steps, not both");
        if (!s.duration && !s.steps) t->missing("duration", "scene.duration (s) or scene.steps");
    }
    return s;
}

ContactSpec read_contact(const Tab& root) {
    ContactSpec c;
    const Tab t = root.req_sub("contact", "[contact] with model and its parameters");
    c.model = t.choice("model", ContactModel::linear,
                       {{"linear", ContactModel::linear}, {"hertz", ContactModel::hertz}});
    c.tensile = t.choice("tensile", TensileMode::clamp,
                         {{"clamp", TensileMode::clamp}, {"allow", TensileMode::allow}});
    c.smooth_fold_deg =
        t.real_or("smooth_fold_deg", c.smooth_fold_deg, Range{0.0, 90.0, true, false});
    if (const auto l = t.sub("linear")) {
        LinearContactSpec lin;
        lin.k_n = l->real("k_n", positive);
        lin.k_t = l->real_or("k_t", 0.75 * lin.k_n, positive);
        lin.tangential_damping_ratio =
            l->real_or("tangential_damping_ratio", lin.tangential_damping_ratio, non_negative);
        c.linear = lin;
    } else if (c.model == ContactModel::linear) {
        t.missing("linear", "[contact.linear] with k_n when model = \"linear\"");
    }
    return c;
}

std::vector<MaterialSpec> read_materials(const Tab& root) {
    std::vector<MaterialSpec> out;
    const auto tabs = root.tables("materials");
    if (tabs.empty()) root.missing("materials", "at least one [[materials]] entry");
    // a material index is a TypeId
    constexpr std::size_t max_materials = std::size_t{std::numeric_limits<TypeId>::max()} + 1;
    if (tabs.size() > max_materials)
        root.ctx().fail(
            "materials", nullptr,
            fmt::format("at most {} [[materials]] entries, got {}", max_materials, tabs.size()),
            tabs[max_materials].line());
    for (const Tab& t : tabs) {
        MaterialSpec m;
        m.name = t.str("name");
        for (const auto& other : out)
            if (other.name == m.name)
                t.fail("name", fmt::format("material \"{}\" is defined twice", m.name));
        m.density = t.opt_real("density", positive);
        m.youngs_modulus = t.opt_real("youngs_modulus", positive);
        m.poisson_ratio = t.real_or("poisson_ratio", m.poisson_ratio, Range{-1.0, 0.5});
        out.push_back(std::move(m));
    }
    return out;
}

/// A material name that must be defined; returns it.
std::string material_ref(const Tab& t, std::string_view k, const CaseSpec& c,
                         std::optional<std::string> def = std::nullopt) {
    std::string name;
    if (auto v = t.opt_str(k))
        name = *v;
    else if (def)
        return *def;
    else
        t.missing(k, "a material name from [[materials]]");
    if (c.material_index(name) < 0) {
        std::string known;
        for (const auto& m : c.materials) known += (known.empty() ? "\"" : ", \"") + m.name + "\"";
        t.fail(k, fmt::format("unknown material \"{}\"; defined: {}", name, known));
    }
    return name;
}

void require_density(const Tab& t, std::string_view k, const CaseSpec& c, const std::string& name) {
    const auto& m = c.materials[static_cast<std::size_t>(c.material_index(name))];
    if (!m.density)
        t.fail(k, fmt::format("material \"{}\" is used by balls and needs a density (> 0, kg/m^3)",
                              name));
}

std::vector<InteractionSpec> read_interactions(const Tab& root, const CaseSpec& c) {
    std::vector<InteractionSpec> out;
    for (const Tab& t : root.tables("interactions")) {
        InteractionSpec s;
        const toml::node* n = t.node("pair");
        if (!n) t.missing("pair", "an array of 2 material names");
        const auto* a = n->as_array();
        if (!a || a->size() != 2 || !(*a)[0].is_string() || !(*a)[1].is_string())
            t.fail("pair", fmt::format("must be an array of 2 material names, got {}",
                                       a ? fmt::format("{} elements", a->size()) : describe(*n)));
        for (std::size_t i = 0; i < 2; ++i) {
            s.pair[i] = (*a)[i].value_or(std::string());
            if (c.material_index(s.pair[i]) < 0)
                t.fail("pair", fmt::format("unknown material \"{}\"", s.pair[i]));
        }
        for (const auto& o : out)
            if ((o.pair[0] == s.pair[0] && o.pair[1] == s.pair[1]) ||
                (o.pair[0] == s.pair[1] && o.pair[1] == s.pair[0]))
                t.fail("pair", fmt::format("the pair (\"{}\", \"{}\") is given twice (pairs are "
                                           "symmetric)",
                                           s.pair[0], s.pair[1]));
        s.friction = t.real("friction", non_negative);
        s.restitution = t.real("restitution", unit_excl_zero);
        out.push_back(std::move(s));
    }
    return out;
}

std::vector<ParticleSpec> read_particles(const Tab& root, const CaseSpec& c) {
    std::vector<ParticleSpec> out;
    for (const Tab& t : root.tables("particles")) {
        ParticleSpec p;
        p.position = t.vec3("position");
        p.velocity = t.vec3_or("velocity", p.velocity);
        p.angular_velocity = t.vec3_or("angular_velocity", p.angular_velocity);
        p.radius = t.real("radius", positive);
        p.material = material_ref(t, "material", c);
        require_density(t, "material", c, p.material);
        if (c.mill) {
            const Real R = 0.5 * c.mill->diameter;
            const Real rho = std::hypot(p.position[0], p.position[1]);
            if (rho + p.radius > R || p.position[2] - p.radius < 0.0 ||
                p.position[2] + p.radius > c.mill->length)
                t.fail("position", fmt::format("the ball (radius {}) must lie inside the mill: "
                                               "sqrt(x^2 + y^2) + r <= {} and r <= z <= {} - r",
                                               num(p.radius), num(R), num(c.mill->length)));
        }
        out.push_back(p);
    }
    return out;
}

std::vector<WallSpec> read_walls(const Tab& root, const CaseSpec& c) {
    std::vector<WallSpec> out;
    for (const Tab& t : root.tables("walls")) {
        WallSpec w;
        if (!t.has("type")) t.missing("type", "\"plane\" or \"mesh\"");
        w.type = t.choice("type", WallType::plane,
                          {{"plane", WallType::plane}, {"mesh", WallType::mesh}});
        if (w.type == WallType::plane) {
            for (auto k : {"file", "scale", "offset"}) t.forbid(k, "only for type = \"mesh\"");
            w.point = t.vec3("point");
            w.normal = t.vec3("normal");
            const Real len = std::sqrt(w.normal[0] * w.normal[0] + w.normal[1] * w.normal[1] +
                                       w.normal[2] * w.normal[2]);
            if (!(len > 1e-12) || !std::isfinite(len))
                t.fail("normal", "must be a non-zero vector");
            for (auto& x : w.normal) x /= len;
        } else {
            for (auto k : {"point", "normal"}) t.forbid(k, "only for type = \"plane\"");
            if (!t.has("file")) t.missing("file", "an STL or OFF mesh file");
            w.file = *t.opt_file("file");
            w.scale = t.real_or("scale", w.scale, positive);
            w.offset = t.vec3_or("offset", w.offset);
        }
        w.material = material_ref(t, "material", c);
        out.push_back(std::move(w));
    }
    return out;
}

OutputSpec read_output(const Tab& root, const Ctx& ctx) {
    OutputSpec o;
    const auto t = root.sub("output");
    if (!t) {
        o.file = ctx.base / o.file;
        return o;
    }
    constexpr std::int64_t big = std::int64_t{1} << 50;
    if (auto f = t->opt_str("file")) o.file = *f;
    if (o.file.is_relative()) o.file = ctx.base / o.file;
    o.trajectory_every = t->int_or("trajectory_every", o.trajectory_every, 0, big);
    o.checkpoint_every = t->int_or("checkpoint_every", o.checkpoint_every, 0, big);
    o.timeseries_every = t->int_or("timeseries_every", o.timeseries_every, 0, big);
    o.xdmf = t->bool_or("xdmf", o.xdmf);
    o.ball_energies = t->bool_or("ball_energies", o.ball_energies);
    o.progress_interval = t->real_or("progress_interval", o.progress_interval, positive);
    o.force_threshold = t->real_or("force_threshold", o.force_threshold, non_negative);
    if (const auto s = t->sub("spectra")) {
        o.spectra = s->bool_or("enabled", o.spectra);
        o.spectra_bins = s->int_or("bins", o.spectra_bins, 1, 100000);
        o.spectra_e_min = s->real_or("e_min", o.spectra_e_min, positive);
        o.spectra_e_max = s->real_or("e_max", o.spectra_e_max, positive);
        if (!(o.spectra_e_max > o.spectra_e_min))
            s->fail(s->has("e_max") ? "e_max" : "e_min",
                    fmt::format("must satisfy e_min < e_max, got e_min = {}, e_max = {}",
                                num(o.spectra_e_min), num(o.spectra_e_max)));
    }
    if (const auto p = t->sub("pdp")) {
        o.pdp = p->bool_or("enabled", o.pdp);
        o.pdp_nx = p->int_or("nx", o.pdp_nx, 1, 100000);
        o.pdp_ny = p->int_or("ny", o.pdp_ny, 1, 100000);
        o.pdp_every = p->int_or("every", o.pdp_every, 1, big);
    }
    if (const auto k = t->sub("kinematics")) {
        const Range deg{0.0, 360.0, true, true};
        o.kinematics_from_deg = k->real_or("sector_from_deg", o.kinematics_from_deg, deg);
        o.kinematics_to_deg = k->real_or("sector_to_deg", o.kinematics_to_deg, deg);
        if (!(o.kinematics_to_deg > o.kinematics_from_deg))
            k->fail(k->has("sector_to_deg") ? "sector_to_deg" : "sector_from_deg",
                    fmt::format("must satisfy sector_from_deg < sector_to_deg (mill angles in "
                                "[0, 360]), got sector_from_deg = {}, sector_to_deg = {}",
                                num(o.kinematics_from_deg), num(o.kinematics_to_deg)));
    }
    o.blocks = t->int_or("blocks", o.blocks, 1, 64);
    if (const auto tr = t->sub("trace")) {
        o.trace_every = tr->int_or("every", o.trace_every, 1, big);
        if (const toml::node* n = tr->node("ids")) {
            const auto* a = n->as_array();
            if (!a)
                tr->fail("ids", fmt::format("must be an array of particle ids (integers >= 0), "
                                            "got {}",
                                            describe(*n)));
            for (const auto& e : *a) {
                const auto* i = e.as_integer();
                if (!i || i->get() < 0)
                    tr->fail("ids",
                             fmt::format("every id must be an integer >= 0, got {}", describe(e)));
                if (std::find(o.trace_ids.begin(), o.trace_ids.end(), i->get()) !=
                    o.trace_ids.end())
                    tr->fail("ids", fmt::format("id {} is listed twice", i->get()));
                o.trace_ids.push_back(i->get());
            }
        }
    }
    return o;
}

MillSpec read_mill(const Tab& t, const CaseSpec& c) {
    MillSpec m;
    m.diameter = t.real("diameter", positive);
    m.length = t.real("length", positive);
    m.material = material_ref(t, "material", c);
    m.end_wall_material = material_ref(t, "end_wall_material", c, m.material);
    const Tab s = t.req_sub("speed", "[mill.speed] with fraction_critical or rpm");
    m.speed.fraction_critical = s.opt_real("fraction_critical", Range{0.0, 2.0, false, true});
    m.speed.rpm = s.opt_real("rpm", positive);
    if (m.speed.fraction_critical && m.speed.rpm)
        s.fail("rpm", "give either mill.speed.fraction_critical or mill.speed.rpm, not both");
    if (!m.speed.fraction_critical && !m.speed.rpm)
        s.missing("fraction_critical", "mill.speed.fraction_critical (0, 2] or mill.speed.rpm > 0");
    m.speed.critical_diameter = s.choice("critical_diameter", CriticalDiameter::shell_minus_ball,
                                         {{"shell_minus_ball", CriticalDiameter::shell_minus_ball},
                                          {"shell", CriticalDiameter::shell}});
    return m;
}

/// lifters.from = "RESULT.h5:STEP" (STEP: a wear step number or "last").
std::optional<LiftersFromSpec> read_lifters_from(const Tab& t) {
    const auto v = t.opt_str("from");
    if (!v) return std::nullopt;
    const auto bad = [&](std::string why) {
        t.fail("from", fmt::format("must be \"RESULT.h5:STEP\" with STEP a wear step number "
                                   "(0 = the profile before the first step) or \"last\" (the "
                                   "profile after the last step); {}, got \"{}\"",
                                   why, *v));
    };
    const auto colon = v->rfind(':');
    if (colon == std::string::npos || colon == 0) bad("no \"FILE:\" before the step");
    LiftersFromSpec f;
    f.text = *v;
    const std::string step = v->substr(colon + 1);
    if (step != "last") {
        if (step.empty() || step.size() > 6 ||
            !std::all_of(step.begin(), step.end(), [](char ch) { return ch >= '0' && ch <= '9'; }))
            bad("the step after the last ':' is not a number");
        f.step = std::stoll(step);
    }
    fs::path p(v->substr(0, colon));
    if (p.is_relative()) p = t.ctx().base / p;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec))
        t.fail("from", fmt::format("file \"{}\" does not exist (relative paths are relative to "
                                   "the case file's folder)",
                                   p.string()));
    f.file = p;
    return f;
}

/// [[lifters.operators]]: type and height, in order.
std::vector<ProfileOpSpec> read_operators(const Tab& t) {
    std::vector<ProfileOpSpec> out;
    for (const Tab& o : t.tables("operators")) {
        ProfileOpSpec op;
        const auto height = o.opt_real("height", Range{-inf, inf, false, false});
        if (!o.has("type")) o.missing("type", "\"shim\", \"raise\" or \"reverse\"");
        op.type = o.choice("type", ProfileOpType::raise,
                           {{"shim", ProfileOpType::shim},
                            {"raise", ProfileOpType::raise},
                            {"reverse", ProfileOpType::reverse}});
        op.line = o.line();
        switch (op.type) {
        case ProfileOpType::shim:
            // the bar must also be lower than the lifter's base is wide (checked on the profile)
            if (!height) o.missing("height", "the bar's height [m], > 0");
            if (!(*height > 0)) o.fail("height", fmt::format("must be > 0, got {}", num(*height)));
            op.height = *height;
            break;
        case ProfileOpType::raise:
            if (!height) o.missing("height", "the uniform change of height [m], finite, not 0");
            if (*height == 0.0) o.fail("height", "must not be 0 (a raise by 0 does nothing)");
            op.height = *height;
            break;
        case ProfileOpType::reverse:
            o.forbid("height", "type = \"reverse\" has no parameter");
            break;
        }
        out.push_back(op);
    }
    return out;
}

LifterSpec read_lifters(const Tab& t, const CaseSpec& c) {
    LifterSpec l;
    const MillSpec& mill = *c.mill;
    l.count = t.integer("count", 1, 1000);
    const int sources = int(t.has("profile")) + int(t.has("shape")) + int(t.has("height_grid")) +
                        int(t.has("from"));
    if (sources == 0)
        t.missing("profile", "one of lifters.profile, [lifters.shape], lifters.height_grid or "
                             "lifters.from");
    if (sources > 1)
        t.fail(t.conflict({"profile", "shape", "height_grid", "from"}),
               "give only one of lifters.profile, [lifters.shape], lifters.height_grid and "
               "lifters.from");
    l.profile = t.opt_file("profile");
    l.height_grid = t.opt_file("height_grid");
    l.from = read_lifters_from(t);
    l.operators = read_operators(t);
    if (const auto s = t.sub("shape")) {
        LifterShapeSpec sh;
        if (!s->has("type")) s->missing("type", "\"rectangle\" or \"trapezoid\"");
        sh.type =
            s->choice("type", ShapeType::rectangle,
                      {{"rectangle", ShapeType::rectangle}, {"trapezoid", ShapeType::trapezoid}});
        sh.width = s->real("width", positive);
        sh.height = s->real("height", positive);
        const Range angle{0.0, 90.0, false, true};
        if (sh.type == ShapeType::rectangle) {
            s->forbid("front_angle_deg", "a rectangle has 90 degree faces; use type = "
                                         "\"trapezoid\"");
            s->forbid("back_angle_deg", "a rectangle has 90 degree faces; use type = "
                                        "\"trapezoid\"");
        } else {
            sh.front_angle_deg = s->real("front_angle_deg", angle);
            sh.back_angle_deg = s->real_or("back_angle_deg", sh.front_angle_deg, angle);
            const Real deg = pi / 180.0;
            const Real top = sh.width - sh.height / std::tan(sh.front_angle_deg * deg) -
                             sh.height / std::tan(sh.back_angle_deg * deg);
            if (!(top > 0.0))
                s->fail("height",
                        fmt::format("the faces of the trapezoid meet below its top: width - "
                                    "height (cot front + cot back) = {} m must be > 0",
                                    numg(top)));
        }
        const Real R = 0.5 * mill.diameter;
        if (!(sh.height < 0.5 * R))
            s->fail("height", fmt::format("must be < D/4 = {} m (half the shell radius), got {}",
                                          num(0.5 * R), num(sh.height)));
        // Base width is measured along the shell: all lifters must fit the circumference.
        if (!(static_cast<Real>(l.count) * sh.width < pi * mill.diameter))
            t.fail("count",
                   fmt::format("{} lifters of width {} m need {} m of shell, more than "
                               "its circumference pi D = {} m",
                               l.count, num(sh.width), numg(static_cast<Real>(l.count) * sh.width),
                               numg(pi * mill.diameter)));
        l.shape = sh;
    }
    if (l.height_grid) {
        t.forbid("segments", "the height grid file defines the wear cells");
        t.forbid("axial_segments", "the height grid file defines the wear cells");
    }
    if (l.from) {
        t.forbid("segments", "the stored wear step of lifters.from defines the wear cells");
        t.forbid("axial_segments", "the stored wear step of lifters.from defines the wear cells");
    }
    if (!t.has("segments") && !l.shape)
        t.forbid("cell_spacing", "only with lifters.segments (without it the profile's own nodes "
                                 "are the wear cells)");
    l.segments = t.opt_int("segments", 1, 10000);
    if (l.shape && !l.segments) l.segments = 20;
    l.cell_spacing = t.choice("cell_spacing", CellSpacing::graded,
                              {{"graded", CellSpacing::graded}, {"uniform", CellSpacing::uniform}});
    l.axial_segments = t.int_or("axial_segments", l.axial_segments, 1, 10000);
    l.discretisation =
        t.choice("discretisation", Discretisation::vertical,
                 {{"vertical", Discretisation::vertical}, {"radial", Discretisation::radial}});
    if (l.discretisation == Discretisation::radial) {
        l.pivot = t.opt_reals<2>("pivot");
        if (!l.pivot) t.missing("pivot", "the pivot (s_o, h_o) [m] of discretisation = \"radial\"");
    } else {
        t.forbid("pivot", "only with discretisation = \"radial\"");
    }
    l.material = material_ref(t, "material", c, mill.material);
    l.angle_offset_deg = t.real_or("angle_offset_deg", 0.0, Range{0.0, 360.0, true, false});
    for (const Tab& k : t.tables("kinds")) {
        LifterKindSpec ks;
        if (int(k.has("profile")) + int(k.has("height_grid")) + int(k.has("from")) > 1)
            k.fail(k.conflict({"profile", "height_grid", "from"}),
                   "give at most one of profile, height_grid and from (none: the kind starts "
                   "from the case's lifter)");
        ks.profile = k.opt_file("profile");
        ks.height_grid = k.opt_file("height_grid");
        ks.from = read_lifters_from(k);
        ks.operators = read_operators(k);
        ks.line = k.line();
        l.kinds.push_back(std::move(ks));
    }
    if (const toml::node* n = t.node("pattern")) {
        const auto kinds = static_cast<std::int64_t>(l.n_kinds());
        const auto* a = n->as_array();
        if (!a || a->empty())
            t.fail("pattern", fmt::format("must be a non-empty array of lifter kinds (integers in "
                                          "[0, {}]), got {}",
                                          kinds - 1, describe(*n)));
        l.pattern.clear();
        for (const auto& e : *a) {
            const auto* i = e.as_integer();
            if (!i || i->get() < 0 || i->get() >= kinds)
                t.fail("pattern",
                       fmt::format("every entry must be a lifter kind, an integer in [0, {}] "
                                   "(the [[lifters.kinds]]{}), got {}",
                                   kinds - 1, l.kinds.empty() ? ": none given, kind 0 only" : "",
                                   describe(e)));
            l.pattern.push_back(i->get());
        }
        if (static_cast<std::int64_t>(l.pattern.size()) > l.count)
            t.fail("pattern", fmt::format("has {} entries for {} lifters (lifters.count)",
                                          l.pattern.size(), l.count));
    } else if (l.kinds.size() > 1) {
        t.missing("pattern", "the kind of each lifter, e.g. pattern = [0, 1] (lifter k is of "
                             "kind pattern[k mod len])");
    }
    return l;
}

ChargeSpec read_charge(const Tab& t, const CaseSpec& c) {
    ChargeSpec ch;
    ch.filling = t.opt_real("filling", Range{0.0, 0.6, false, true});
    ch.count = t.opt_int("count", 1, 1'000'000'000);
    if (ch.filling && ch.count)
        t.fail("count", "give either charge.filling or charge.count, not both");
    if (!ch.filling && !ch.count)
        t.missing("filling", "charge.filling (J in (0, 0.6]) or charge.count (>= 1)");
    if (ch.count) t.forbid("porosity", "charge.porosity is only used with charge.filling");
    if (ch.count)
        t.forbid("hold_filling", "charge.hold_filling holds a filling J: give charge.filling");
    ch.hold_filling = t.bool_or("hold_filling", ch.hold_filling);
    ch.porosity = t.real_or("porosity", ch.porosity, open_unit);
    ch.material = material_ref(t, "material", c);
    require_density(t, "material", c, ch.material);
    ch.fraction_by = t.choice("fraction_by", FractionBasis::mass,
                              {{"mass", FractionBasis::mass}, {"number", FractionBasis::number}});
    const char* basis = ch.fraction_by == FractionBasis::mass ? "mass" : "number";
    const auto sizes = t.tables("sizes");
    if (sizes.empty()) t.missing("sizes", "at least one [[charge.sizes]] with diameter, fraction");
    Real sum = 0.0;
    for (const Tab& s : sizes) {
        SizeClassSpec z;
        z.diameter = s.real("diameter", positive);
        z.fraction = s.real("fraction", unit_excl_zero);
        for (const auto& o : ch.sizes)
            if (o.diameter == z.diameter)
                s.fail("diameter", fmt::format("diameter {} is listed twice", num(z.diameter)));
        sum += z.fraction;
        ch.sizes.push_back(z);
    }
    if (!charge::fractions_sum_to_one(sum))
        sizes.front().ctx().fail(
            t.key("sizes"), nullptr,
            fmt::format("the {} fractions (charge.fraction_by = \"{}\") must sum to 1 within {}, "
                        "got {}",
                        basis, basis, num(charge::fraction_sum_tolerance), numg(sum)),
            sizes.front().line());
    ch.seed = static_cast<std::uint64_t>(
        t.int_or("seed", 1, 0, std::numeric_limits<std::int64_t>::max()));
    return ch;
}

RunSpec read_run(const Tab& t) {
    RunSpec r;
    r.settle_revolutions = t.real_or("settle_revolutions", 0.0, Range{0.0, 1e6, true, true});
    r.record_revolutions = t.real("record_revolutions", Range{0.0, 1e6, false, true});
    return r;
}

/// The keys of a wear law, inline ([wear.law]) or in a law file (its top level): every key is
/// type-checked before a missing one is reported.
WearLaw read_law_table(const Tab& t) {
    WearLaw law;
    const auto material = t.opt_str("material");
    const auto W = t.opt_real("W", positive);
    const auto unit = t.opt_str("W_unit");
    law.a_impact = t.real_or("a_impact", law.a_impact, non_negative);
    law.a_abrasion = t.real_or("a_abrasion", law.a_abrasion, non_negative);
    if (const auto cal = t.sub("calibration")) {
        law.cal_case = cal->opt_str("case").value_or("");
        law.cal_measured = cal->opt_str("measured").value_or("");
        law.cal_value = cal->real_or("value", 0.0, non_negative);
        law.cal_life_hours = cal->real_or("life_hours", 0.0, non_negative);
        law.cal_date = cal->opt_str("date").value_or("");
        law.cal_commit = cal->opt_str("commit").value_or("");
        law.cal_trial_W = cal->real_or("trial_W", 0.0, non_negative);
        law.cal_trial_hours = cal->real_or("trial_hours", 0.0, non_negative);
        if (!law.cal_measured.empty() && law.cal_measured != "area_fraction" &&
            law.cal_measured != "volume_fraction" && law.cal_measured != "max_height")
            cal->fail("measured", fmt::format("must be \"area_fraction\", \"volume_fraction\" or "
                                              "\"max_height\", got \"{}\"",
                                              law.cal_measured));
    }
    if (!material) t.missing("material", "the liner material's name (a string)");
    law.material = *material;
    if (!W) t.missing("W", "the wear rate W > 0 in m^3 per J of weighted energy (real time)");
    if (!unit) t.missing("W_unit", "the unit of W: \"m^3/J\" or \"mm^3/J\"");
    if (*unit == "m^3/J")
        law.W = *W;
    else if (*unit == "mm^3/J")
        law.W = *W * 1e-9;
    else
        t.fail("W_unit", fmt::format("must be \"m^3/J\" or \"mm^3/J\", got \"{}\"", *unit));
    if (law.a_impact == 0.0 && law.a_abrasion == 0.0)
        t.fail(t.has("a_abrasion") ? "a_abrasion" : "a_impact",
               "a_impact and a_abrasion cannot both be 0 (nothing would wear)");
    return law;
}

WearSpec read_wear(const Tab& t) {
    WearSpec w;
    // the law first: its keys' types are checked before the keys that exclude each other
    if (const toml::node* ln = t.node("law")) {
        if (ln->is_string()) {
            w.law = read_wear_law(*t.opt_file("law"));
        } else if (const auto lt = t.sub("law")) {
            w.law = read_law_table(*lt);
        } else {
            t.fail("law", fmt::format("must be a law file name (a string, relative to the case "
                                      "file) or a table of the law's keys, got {}",
                                      describe(*ln)));
        }
    }
    w.steps = t.integer("steps", 1, 1000);
    w.a_impact = t.real_or("a_impact", w.a_impact, non_negative);
    w.a_abrasion = t.real_or("a_abrasion", w.a_abrasion, non_negative);
    if (w.a_impact == 0.0 && w.a_abrasion == 0.0)
        t.fail(t.has("a_abrasion") ? "a_abrasion" : "a_impact",
               "a_impact and a_abrasion cannot both be 0 (nothing would wear)");
    const bool real_time = t.has("rate_real") || t.has("real_time");
    const int n = int(t.has("rate")) + int(real_time) + int(t.has("target_area_fraction")) +
                  int(t.has("target_volume_fraction")) + int(t.has("law"));
    if (n == 0)
        t.missing("law", "one of wear.law (a wear law in real time), wear.rate, wear.rate_real "
                         "with wear.real_time, wear.target_area_fraction, "
                         "wear.target_volume_fraction");
    if (n > 1) {
        const std::string_view second =
            t.conflict({"law", "rate", "rate_real", "real_time", "target_area_fraction",
                        "target_volume_fraction"});
        t.fail(second, "give only one of wear.law, wear.rate, wear.rate_real + wear.real_time, "
                       "wear.target_area_fraction, wear.target_volume_fraction");
    }
    // real time per step: fixed hours or adaptive (the default), with a law only
    const auto hours = t.opt_real("hours_per_step", positive);
    const auto depth = t.opt_real("max_depth_per_step", positive);
    if (hours && depth)
        t.fail(t.conflict({"hours_per_step", "max_depth_per_step"}),
               "give only one of wear.hours_per_step (fixed) and wear.max_depth_per_step "
               "(adaptive)");
    if (!w.law) {
        t.forbid("hours_per_step", "only with wear.law (the hours of a step need a wear law in "
                                   "real time; wear.real_time gives them in seconds)");
        t.forbid("max_depth_per_step", "only with wear.law");
    }
    if (hours) {
        w.time = WearTime::fixed;
        w.hours_per_step = *hours;
    }
    if (depth) w.max_depth_per_step = *depth;
    if (const auto lt = t.sub("life")) {
        LifeSpec& l = w.life;
        l.max_height =
            lt->opt_real("max_height", Range{-inf, inf, false, false}).value_or(l.max_height);
        l.min_thickness = lt->opt_real("min_thickness", non_negative).value_or(l.min_thickness);
        l.power_drop = lt->opt_real("power_drop", open_unit).value_or(l.power_drop);
        l.shoulder_drop = lt->opt_real("shoulder_drop", Range{0.0, 360.0, false, false})
                              .value_or(l.shoulder_drop);
        l.area_fraction = lt->opt_real("area_fraction", open_unit).value_or(l.area_fraction);
        l.volume_fraction = lt->opt_real("volume_fraction", open_unit).value_or(l.volume_fraction);
        if (!w.law && !real_time)
            t.fail("life", "a lifter life in hours needs real time: wear.law (or wear.rate_real "
                           "with wear.real_time)");
    }
    if (w.law) {
        w.scaling = WearScaling::law;
        for (auto k : {"a_impact", "a_abrasion"})
            t.forbid(k, fmt::format("the wear law gives the weights ({})",
                                    w.law->file.empty() ? std::string("[wear.law]")
                                                        : w.law->file.string()));
        w.a_impact = w.law->a_impact;
        w.a_abrasion = w.law->a_abrasion;
    } else if (t.has("rate")) {
        w.scaling = WearScaling::rate;
        w.rate = t.real("rate", positive);
    } else if (real_time) {
        w.scaling = WearScaling::real_time;
        w.rate_real = t.real("rate_real", positive);
        w.real_time = t.real("real_time", positive);
    } else if (t.has("target_area_fraction")) {
        w.scaling = WearScaling::target_area_fraction;
        w.target_fraction = t.real("target_area_fraction", open_unit);
    } else {
        w.scaling = WearScaling::target_volume_fraction;
        w.target_fraction = t.real("target_volume_fraction", open_unit);
    }
    // Heights are measured from a reference line, not always the shell: Lethabo's valley is
    // h = 0 with a thick plate beneath, so y_min may be negative (docs/validation.md §3).
    w.y_min = t.real_or("y_min", w.y_min, Range{-inf, inf, false, false});
    w.energies = t.choice("energies", WearEnergies::dem,
                          {{"dem", WearEnergies::dem}, {"surrogate", WearEnergies::surrogate}});
    if (w.energies == WearEnergies::surrogate) {
        if (!t.has("surrogate"))
            t.missing("surrogate", "the model file of `millwear surrogate fit` (TOML)");
        w.surrogate = *t.opt_file("surrogate");
    } else {
        t.forbid("surrogate", "only with wear.energies = \"surrogate\"");
    }
    w.fixed_nodes = t.choice("fixed_nodes", w.fixed_nodes,
                             {{"thesis", FixedNodes::thesis}, {"isolated", FixedNodes::isolated}});
    w.require_convergence = t.bool_or("require_convergence", w.require_convergence);
    if (const auto o = t.sub("objective")) {
        ObjectiveSpec& s = w.objective;
        s.lambda = o->real_or("lambda", s.lambda, non_negative);
        s.alpha = o->real_or("alpha", s.alpha, non_negative);
        s.beta = o->real_or("beta", s.beta, non_negative);
        s.delta = o->real_or("delta", s.delta, non_negative);
        s.axial_smoothing =
            o->real_or("axial_smoothing", s.axial_smoothing, Range{0.0, 1000.0, true, true});
        s.gamma = o->real_or("gamma", s.gamma, non_negative);
        s.coplanarity = o->choice("coplanarity", Coplanarity::enforce,
                                  {{"enforce", Coplanarity::enforce},
                                   {"penalty", Coplanarity::penalty},
                                   {"off", Coplanarity::off}});
        if (s.coplanarity != Coplanarity::penalty)
            o->forbid("coplanarity_weight", "only with coplanarity = \"penalty\"");
        s.coplanarity_weight = o->real_or("coplanarity_weight", s.coplanarity_weight, positive);
        s.negative_wear =
            o->choice("negative_wear", NegativeWear::bound,
                      {{"bound", NegativeWear::bound}, {"penalty", NegativeWear::penalty}});
        s.conserve_volume = o->bool_or("conserve_volume", s.conserve_volume);
        if (auto opts = o->opt_str("tao_options")) s.tao_options = *opts;
        if (const auto tao = o->sub("tao")) {
            const toml::table& tt = *o->node("tao")->as_table();
            for (const auto& [k, v] : tt) {
                std::string val;
                if (const auto* sv = v.as_string())
                    val = sv->get();
                else if (const auto* iv = v.as_integer())
                    val = fmt::format("{}", iv->get());
                else if (const auto* fv = v.as_floating_point())
                    val = num(fv->get());
                else if (const auto* bv = v.as_boolean())
                    val = bv->get() ? "true" : "false";
                else
                    tao->fail(k.str(), "a TAO option value must be a string, number or boolean");
                s.tao.emplace(std::string(k.str()), std::move(val));
            }
        }
    }
    return w;
}
// ---------------------------------------------------------------------------------------------
// Whole-case checks

void check_interactions(const CaseSpec& c, const Ctx& ctx) {
    std::vector<std::string> balls, walls;
    auto add = [](std::vector<std::string>& v, const std::string& s) {
        if (!s.empty() && std::find(v.begin(), v.end(), s) == v.end()) v.push_back(s);
    };
    for (const auto& p : c.particles) add(balls, p.material);
    if (c.charge) add(balls, c.charge->material);
    for (const auto& w : c.walls) add(walls, w.material);
    if (c.mill) {
        add(walls, c.mill->material);
        add(walls, c.mill->end_wall_material);
    }
    if (c.lifters) add(walls, c.lifters->material);
    auto need = [&](const std::string& a, const std::string& b) {
        if (!c.interaction(a, b))
            ctx.fail("interactions", nullptr,
                     fmt::format("no [[interactions]] entry for the pair (\"{}\", \"{}\"); every "
                                 "pair of a ball material with a ball or wall material needs one",
                                 a, b));
    };
    for (std::size_t i = 0; i < balls.size(); ++i) {
        for (std::size_t j = i; j < balls.size(); ++j) need(balls[i], balls[j]);
        for (const auto& w : walls) need(balls[i], w);
    }
}

void check_case(CaseSpec& c, const Tab& root) {
    const Ctx& ctx = root.ctx();
    if (c.kind == CaseKind::scene && c.particles.empty())
        root.missing("particles", "a generic scene needs at least one [[particles]] entry");
    if (c.kind == CaseKind::mill && c.particles.empty() && !c.charge)
        root.missing("charge", "a mill case needs [charge] or explicit [[particles]]");
    check_interactions(c, ctx);

    if (c.contact.model == ContactModel::hertz) {
        const auto tabs = root.tables("materials");
        for (std::size_t i = 0; i < c.materials.size(); ++i)
            if (!c.materials[i].youngs_modulus)
                tabs[i].missing("youngs_modulus",
                                "a Young's modulus > 0 (Pa) for model = \"hertz\"");
    }

    // Ball sizes against the mill.
    if (c.mill && c.charge) {
        Real d_max = 0.0;
        for (const auto& s : c.charge->sizes) d_max = std::max(d_max, s.diameter);
        const Tab ct = *root.sub("charge");
        if (!(d_max <= c.mill->length))
            ctx.fail("charge.sizes", nullptr,
                     fmt::format("the largest ball (d = {} m) does not fit the mill length "
                                 "mill.length = {} m",
                                 num(d_max), num(c.mill->length)),
                     ct.line());
        Real clearance = 0.5 * c.mill->diameter;
        if (c.lifters && c.lifters->shape) clearance -= c.lifters->shape->height;
        if (!(d_max < clearance))
            ctx.fail("charge.sizes", nullptr,
                     fmt::format("the largest ball (d = {} m) must be smaller than the free "
                                 "radius D/2 - lifter height = {} m",
                                 num(d_max), numg(clearance)),
                     ct.line());
    }
    if (c.wear) {
        const Tab wt = *root.sub("wear");
        if (!c.lifters) wt.ctx().fail("wear", nullptr, "wear needs [lifters]", wt.line());
        if (c.lifters->shape && !(c.wear->y_min < c.lifters->shape->height))
            wt.fail("y_min", fmt::format("must be below the lifter height {} m, got {}",
                                         num(c.lifters->shape->height), num(c.wear->y_min)));
    }

    // Time step (docs/physics.md §2): dt above half the critical step is refused.
    if (c.scene.dt && c.contact.linear) {
        const Real crit = critical_time_step(c);
        if (crit > 0.0 && *c.scene.dt > 0.5 * crit) {
            const Tab st = *root.sub("scene");
            st.fail("dt",
                    fmt::format("must be <= 2 sqrt(m_min/k_n)/2 = {} s (m_min = smallest "
                                "ball mass, k_n = {} N/m), got {}",
                                numg(0.5 * crit), num(c.contact.linear->k_n), num(*c.scene.dt)));
        }
    }
}

} // namespace

// ---------------------------------------------------------------------------------------------

int CaseSpec::material_index(std::string_view name) const noexcept {
    for (std::size_t i = 0; i < materials.size(); ++i)
        if (materials[i].name == name) return static_cast<int>(i);
    return -1;
}

const InteractionSpec* CaseSpec::interaction(std::string_view a,
                                             std::string_view b) const noexcept {
    for (const auto& s : interactions)
        if ((s.pair[0] == a && s.pair[1] == b) || (s.pair[0] == b && s.pair[1] == a)) return &s;
    return nullptr;
}

std::span<const std::string_view> known_keys() noexcept {
    return schema;
}

std::string closest_name(std::string_view word, std::span<const std::string> names) {
    std::string best;
    std::size_t best_d = std::numeric_limits<std::size_t>::max();
    for (const std::string& n : names) {
        const std::size_t d = edit_distance(word, n);
        if (d < best_d) best_d = d, best = n;
    }
    if (!best.empty() && best_d <= std::max<std::size_t>(2, word.size() / 3)) return best;
    std::string prefix_of;
    int prefixes = 0;
    for (const std::string& n : names)
        if (!word.empty() && n.size() > word.size() && n.compare(0, word.size(), word) == 0) {
            prefix_of = n;
            ++prefixes;
        }
    return prefixes == 1 ? prefix_of : std::string();
}

Real critical_time_step(const CaseSpec& c) noexcept {
    if (!c.contact.linear) return 0.0;
    Real m_min = inf;
    auto density = [&](const std::string& name) {
        const int i = c.material_index(name);
        return i >= 0 ? c.materials[static_cast<std::size_t>(i)].density.value_or(0.0) : 0.0;
    };
    for (const auto& p : c.particles)
        m_min = std::min(m_min, ball_mass(density(p.material), p.radius));
    if (c.charge)
        for (const auto& s : c.charge->sizes)
            m_min = std::min(m_min, ball_mass(density(c.charge->material), 0.5 * s.diameter));
    if (!(m_min < inf) || !(m_min > 0.0)) return 0.0;
    return 2.0 * std::sqrt(m_min / c.contact.linear->k_n);
}

Override parse_override(std::string_view kv) {
    const auto eq = kv.find('=');
    if (eq == std::string_view::npos)
        throw InputError("--set", std::string(kv), "expected KEY=VALUE (no '=' found)");
    std::string key(kv.substr(0, eq));
    // trim blanks around the key
    const auto b = key.find_first_not_of(" \t");
    const auto e = key.find_last_not_of(" \t");
    key = b == std::string::npos ? std::string() : key.substr(b, e - b + 1);
    if (key.empty()) throw InputError("--set", std::string(kv), "the key before '=' is empty");
    for (std::size_t pos = 0;;) {
        const auto dot = key.find('.', pos);
        const std::string_view part = std::string_view(key).substr(
            pos, dot == std::string::npos ? std::string::npos : dot - pos);
        if (!valid_key_name(part))
            throw InputError("--set", key,
                             fmt::format("\"{}\" is not a valid key: use dotted names of letters, "
                                         "digits, '_' and '-', e.g. charge.sizes.0.diameter",
                                         part));
        if (dot == std::string::npos) break;
        pos = dot + 1;
    }
    std::string value(kv.substr(eq + 1));
    if (value.empty()) throw InputError("--set", key, "the value after '=' is empty");
    return {std::move(key), std::move(value)};
}

CaseSpec parse_case_string(std::string_view text, const fs::path& name_for_messages,
                           std::span<const Override> overrides, const fs::path& base_dir) {
    Ctx ctx;
    ctx.file = name_for_messages.string();
    ctx.base = base_dir;
    toml::table root;
    if (const std::int64_t ln = stray_non_ascii_line(text))
        throw InputError(ctx.file, "(TOML syntax)",
                         "a non-ASCII character outside a string or comment", ln);
    std::int64_t bad_line = 0;
    const std::string shielded = shield(text, bad_line);
    if (bad_line != 0)
        throw InputError(ctx.file, "(TOML syntax)",
                         "characters of Unicode plane 15 (private use) are not allowed", bad_line);
    try {
        root = toml::parse(shielded, ctx.file);
    } catch (const toml::parse_error& e) {
        throw InputError(ctx.file, "(TOML syntax)", unshield(e.description()),
                         static_cast<std::int64_t>(e.source().begin.line));
    }
    unshield_tree(root);
    for (const Override& o : overrides) apply_override(root, o, ctx);
    check_keys(ctx, root, "", "");

    const Tab r(ctx, root, "");
    CaseSpec c;
    c.source = name_for_messages;
    c.kind = r.has("mill") ? CaseKind::mill : CaseKind::scene;
    if (auto t = r.opt_str("title")) c.title = *t;
    if (c.kind == CaseKind::scene)
        for (auto k : {"lifters", "charge", "run", "wear"})
            if (r.has(k)) r.fail(k, "only allowed in a mill case (one with a [mill] table)");

    c.scene = read_scene(r.sub("scene"), c.kind, r);
    c.contact = read_contact(r);
    c.materials = read_materials(r);
    c.interactions = read_interactions(r, c);
    if (c.kind == CaseKind::mill) {
        c.mill = read_mill(*r.sub("mill"), c);
        if (const auto l = r.sub("lifters")) c.lifters = read_lifters(*l, c);
        if (const auto ch = r.sub("charge")) c.charge = read_charge(*ch, c);
        c.run = read_run(r.req_sub("run", "[run] with record_revolutions"));
        if (const auto w = r.sub("wear")) c.wear = read_wear(*w);
        // mixed lifters wear each kind on its own lifters' DEM energies; the surrogate's model
        // gives the energy of one lifter profile
        if (c.wear && c.wear->energies == WearEnergies::surrogate && c.lifters &&
            c.lifters->n_kinds() > 1)
            r.sub("lifters")->fail(
                "kinds", fmt::format("{} lifter kinds with wear.energies = \"surrogate\": the "
                                     "surrogate model gives the energies of one lifter profile, "
                                     "so mixed lifters wear on DEM energies "
                                     "(wear.energies = \"dem\"); give one kind",
                                     c.lifters->n_kinds()));
    }
    c.particles = read_particles(r, c);
    c.walls = read_walls(r, c);
    c.output = read_output(r, ctx);
    check_case(c, r);
    return c;
}

WearLaw read_wear_law(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw InputError(file.string(), "(file)", "cannot open the wear law file");
    std::ostringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    Ctx ctx;
    ctx.file = file.string();
    ctx.base = file.parent_path();
    if (const std::int64_t ln = stray_non_ascii_line(text))
        throw InputError(ctx.file, "(TOML syntax)",
                         "a non-ASCII character outside a string or comment", ln);
    toml::table root;
    try {
        root = toml::parse(text, ctx.file);
    } catch (const toml::parse_error& e) {
        throw InputError(ctx.file, "(TOML syntax)", std::string(e.description()),
                         static_cast<std::int64_t>(e.source().begin.line));
    }
    // the law file's keys are those of [wear.law] at its top level
    for (const auto& [k, v] : root) {
        const std::string name(k.str());
        const std::string q = join("wear.law", name);
        if (const auto* sub = v.as_table()) {
            if (!schema_has_table(q))
                ctx.fail(name, &v,
                         fmt::format("unknown key of a wear law; the keys are: material, "
                                     "W, W_unit, a_impact, a_abrasion, [calibration]"));
            for (const auto& [k2, v2] : *sub)
                if (!schema_has(join(q, k2.str())))
                    ctx.fail(join(name, k2.str()), &v2,
                             "unknown key of [calibration]; the keys are: case, measured, value, "
                             "life_hours, date, commit, trial_W, trial_hours");
        } else if (!schema_has(q)) {
            ctx.fail(name, &v,
                     "unknown key of a wear law; the keys are: material, W, W_unit, a_impact, "
                     "a_abrasion, [calibration]");
        }
    }
    WearLaw law = read_law_table(Tab(ctx, root, ""));
    law.file = file;
    return law;
}

std::string wear_law_toml(const WearLaw& l) {
    auto q = [](const std::string& s) {
        std::string o = "\"";
        for (char ch : s) {
            if (ch == '"' || ch == '\\') o += '\\';
            o += ch;
        }
        return o + "\"";
    };
    std::string t = fmt::format(
        "# Wear law of a liner material (millwear, docs/wear.md §6): V = W (a_impact E_impact +\n"
        "# a_abrasion E_abrasion), the energies of real operating time. Cases use it with\n"
        "# wear.law = \"PATH\" (relative to the case file).\n"
        "material = {}\nW = {:.6e}\nW_unit = \"m^3/J\"\na_impact = {}\na_abrasion = {}\n",
        q(l.material), l.W, num(l.a_impact), num(l.a_abrasion));
    if (!l.cal_measured.empty()) {
        t += "\n[calibration]\n";
        t += fmt::format("case = {}\nmeasured = {}\nvalue = {}\nlife_hours = {}\n", q(l.cal_case),
                         q(l.cal_measured), num(l.cal_value), num(l.cal_life_hours));
        t += fmt::format("date = {}\ncommit = {}\ntrial_W = {:.6e}\ntrial_hours = {:.6g}\n",
                         q(l.cal_date), q(l.cal_commit), l.cal_trial_W, l.cal_trial_hours);
    }
    return t;
}

CaseSpec load_case(const fs::path& file, std::span<const Override> overrides) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw InputError(file.string(), "(file)", "cannot open the case file");
    std::ostringstream ss;
    ss << in.rdbuf();
    fs::path base = file.parent_path();
    if (base.empty()) base = ".";
    return parse_case_string(ss.str(), file, overrides, base);
}

} // namespace mw::io
