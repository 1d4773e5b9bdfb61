// Studies: stages of cases run in order, chained by lifters.from, swept over lists of values,
// restartable, and the tables that compare them (docs/studies.md).
#include "millwear/sim/study.hpp"

#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/provenance.hpp"
#include "millwear/sim/wear_cycle.hpp"

#include <fmt/format.h>
#include <hdf5.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <ostream>
#include <set>
#include <sstream>
#include <string_view>

namespace mw::sim {
namespace {

namespace fs = std::filesystem;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

std::int64_t line_of(const toml::node& n) {
    return static_cast<std::int64_t>(n.source().begin.line);
}

/// Every key of `t` must be one of `allowed`; else InputError naming `prefix.key`.
void only_keys(const fs::path& file, const toml::table& t, const std::string& prefix,
               const std::vector<std::string>& allowed) {
    for (const auto& [k, v] : t) {
        const std::string key(k.str());
        if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        const std::string near = io::closest_name(key, allowed);
        throw InputError(
            file.string(), prefix.empty() ? key : prefix + "." + key,
            fmt::format("unknown key{}; allowed here: {}",
                        near.empty() ? "" : fmt::format(" (did you mean \"{}\"?)", near), list),
            line_of(v));
    }
}

std::string need_string(const fs::path& file, const toml::table& t, const std::string& key,
                        const std::string& prefix, const std::string& what) {
    const toml::node* n = t.get(key);
    if (n == nullptr)
        throw InputError(file.string(), prefix + "." + key, "missing: " + what, line_of(t));
    const auto v = n->value<std::string>();
    if (!v || v->empty())
        throw InputError(file.string(), prefix + "." + key, "must be a non-empty string: " + what,
                         line_of(*n));
    return *v;
}

/// A sweep value as override text (a TOML value: strings quoted) and as a name part.
std::pair<std::string, std::string> value_text(const fs::path& file, const std::string& key,
                                               const toml::node& n) {
    std::ostringstream os;
    if (n.is_string()) {
        const std::string s = *n.value<std::string>();
        std::string q = "\"";
        for (char c : s) q += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
        return {q + "\"", s};
    }
    if (n.is_integer())
        os << *n.value<std::int64_t>();
    else if (n.is_floating_point())
        os << fmt::format("{}", *n.value<double>());
    else if (n.is_boolean())
        os << (*n.value<bool>() ? "true" : "false");
    else
        throw InputError(file.string(), key,
                         "a sweep value must be a number, a boolean or a string", line_of(n));
    return {os.str(), os.str()};
}

/// A name part from a value: letters, digits, '.', '-', '+' and '_' kept, anything else '-'.
std::string name_part(const std::string& s) {
    std::string out;
    for (char c : s)
        out += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '+' ||
                c == '_')
                   ? c
                   : '-';
    return out;
}

/// TOML string of a path with the step ("/abs/a.h5:last").
std::string quoted(const std::string& v) {
    std::string q = "\"";
    for (char c : v) q += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
    return q + "\"";
}

std::string join_lines(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : "\n") + x;
    return s;
}

// ---- reading results (rank 0, one process) ---------------------------------------------------

/// Every numeric scalar attribute of `obj` in `f`, in name order.
std::vector<std::pair<std::string, double>> numeric_attrs(const output::H5File& f,
                                                          const std::string& obj) {
    std::vector<std::pair<std::string, double>> out;
    if (!f.exists(obj)) return out;
    const hid_t o = H5Oopen(f.handle(), obj.c_str(), H5P_DEFAULT);
    if (o < 0) return out;
    const auto visit = [](hid_t loc, const char* name, const H5A_info_t*, void* data) -> herr_t {
        auto& list = *static_cast<std::vector<std::pair<std::string, double>>*>(data);
        const hid_t a = H5Aopen(loc, name, H5P_DEFAULT);
        if (a < 0) return 0;
        const hid_t t = H5Aget_type(a);
        const hid_t sp = H5Aget_space(a);
        const H5T_class_t cls = H5Tget_class(t);
        double v = nan;
        if ((cls == H5T_INTEGER || cls == H5T_FLOAT) && H5Sget_simple_extent_npoints(sp) == 1 &&
            H5Aread(a, H5T_NATIVE_DOUBLE, &v) >= 0)
            list.emplace_back(name, v);
        H5Sclose(sp);
        H5Tclose(t);
        H5Aclose(a);
        return 0;
    };
    hsize_t idx = 0;
    H5Aiterate2(o, H5_INDEX_NAME, H5_ITER_INC, &idx, visit, &out);
    H5Oclose(o);
    return out;
}

/// The names of the groups directly under `obj`.
std::vector<std::string> subgroups(const output::H5File& f, const std::string& obj) {
    std::vector<std::string> out;
    if (!f.exists(obj)) return out;
    const hid_t g = H5Gopen2(f.handle(), obj.c_str(), H5P_DEFAULT);
    if (g < 0) return out;
    const auto visit = [](hid_t loc, const char* name, const H5L_info_t*, void* data) -> herr_t {
        const hid_t c = H5Oopen(loc, name, H5P_DEFAULT);
        if (c < 0) return 0;
        if (H5Iget_type(c) == H5I_GROUP)
            static_cast<std::vector<std::string>*>(data)->push_back(name);
        H5Oclose(c);
        return 0;
    };
    hsize_t idx = 0;
    H5Literate(g, H5_INDEX_NAME, H5_ITER_INC, &idx, visit, &out);
    H5Gclose(g);
    return out;
}

std::string attr_str(const output::H5File& f, const std::string& obj, const std::string& name) {
    return f.exists(obj) && f.has_attr(obj, name) ? f.attr_string(obj, name) : std::string();
}

double attr_num(const output::H5File& f, const std::string& obj, const std::string& name) {
    return f.exists(obj) && f.has_attr(obj, name) ? f.attr_double(obj, name) : nan;
}

/// What a finished stage's result says of itself: whether it is complete (committed, no failed
/// wear step) and from which case text and overrides.
struct StoredRun {
    bool readable = false;
    bool failed = false;
    std::string case_text, overrides, finished;
};

StoredRun stored_run(const fs::path& path) {
    StoredRun r;
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) return r;
    try {
        const output::H5File f = output::H5File::open_read(MPI_COMM_SELF, path);
        if (!f.exists("/provenance") || !f.exists("/summary")) return r;
        r.case_text = f.exists("/provenance/case_text") ? f.read_text("/provenance/case_text")
                                                        : std::string();
        r.overrides = attr_str(f, "/provenance", "overrides");
        r.finished = attr_str(f, "/provenance", "finished_utc");
        r.failed = f.exists("/wear") && f.has_attr("/wear", "failed_step");
        r.readable = true;
    } catch (const std::exception&) {
        r.readable = false; // an unreadable file is rerun
    }
    return r;
}

std::string read_file_text(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    if (!in) return {};
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// ---- CSV and markdown -------------------------------------------------------------------------

std::string csv_field(const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
}

std::string num_text(double v) {
    if (std::isnan(v)) return "NaN";
    return fmt::format("{:.10g}", v);
}

/// A table: column names in order of first appearance, rows of name -> text.
struct Table {
    std::vector<std::string> cols;
    std::vector<std::map<std::string, std::string>> rows;
    void add_col(const std::string& c) {
        if (std::find(cols.begin(), cols.end(), c) == cols.end()) cols.push_back(c);
    }
    void set(std::map<std::string, std::string>& row, const std::string& c, std::string v) {
        add_col(c);
        row[c] = std::move(v);
    }
    void write_csv(const fs::path& p) const {
        std::ofstream o(p);
        for (std::size_t i = 0; i < cols.size(); ++i) o << (i ? "," : "") << csv_field(cols[i]);
        o << "\n";
        for (const auto& r : rows) {
            for (std::size_t i = 0; i < cols.size(); ++i) {
                const auto it = r.find(cols[i]);
                o << (i ? "," : "") << csv_field(it == r.end() ? std::string() : it->second);
            }
            o << "\n";
        }
        if (!o) throw RunFailure("cannot write " + p.string());
    }
};

/// Whether a /summary attribute is the spread of a number (written beside it by the run):
/// sd, range ends, or confidence bounds.
bool is_spread(const std::string& name) {
    for (const char* w : {"_sd", "_spread", "_earliest", "_latest", "_min", "_max", "_ci"})
        if (name.find(w) != std::string::npos) return true;
    return false;
}

std::string fmt_num(double v, const char* spec) {
    return std::isnan(v) ? std::string("—") : fmt::format(fmt::runtime(spec), v);
}

} // namespace

// ---- the study file -----------------------------------------------------------------------------

Study load_study(const fs::path& file, const std::vector<std::string>& extra) {
    const std::string fname = file.string();
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) throw InputError(fname, "study", "file not found");
    toml::table root;
    try {
        root = toml::parse_file(fname);
    } catch (const toml::parse_error& e) {
        throw InputError(fname, "study",
                         fmt::format("not valid TOML: {}", std::string(e.description())),
                         static_cast<std::int64_t>(e.source().begin.line));
    }
    only_keys(file, root, "", {"study"});
    const toml::table* st = root["study"].as_table();
    if (st == nullptr)
        throw InputError(fname, "study", "missing: a [study] table with [[study.stage]] tables");
    only_keys(file, *st, "study", {"title", "stage", "sweep"});
    Study s;
    s.file = file;
    s.title = st->get("title") ? need_string(file, *st, "title", "study", "the study's title")
                               : file.stem().string();
    const fs::path base = fs::absolute(file).parent_path();

    // the written stages
    struct Written {
        std::string name, key, from_stage, from_step;
        fs::path case_file;
        std::vector<std::string> sets;
    };
    std::vector<Written> written;
    const toml::array* stages = st->get_as<toml::array>("stage");
    if (stages == nullptr || stages->empty())
        throw InputError(fname, "study.stage",
                         "missing: at least one [[study.stage]] with name and case");
    for (std::size_t i = 0; i < stages->size(); ++i) {
        const std::string key = fmt::format("study.stage.{}", i);
        const toml::table* t = stages->get(i)->as_table();
        if (t == nullptr) throw InputError(fname, key, "must be a table ([[study.stage]])");
        only_keys(file, *t, key, {"name", "case", "set", "lifters_from"});
        Written w;
        w.key = key;
        w.name = need_string(file, *t, "name", key, "the stage's name (its result is DIR/NAME.h5)");
        if (w.name != name_part(w.name) || w.name.front() == '.')
            throw InputError(fname, key + ".name",
                             fmt::format("\"{}\": a name of letters, digits, '.', '-', '+' and "
                                         "'_' only, not starting with '.' (it names DIR/NAME.h5)",
                                         w.name),
                             line_of(*t->get("name")));
        for (const auto& o : written)
            if (o.name == w.name)
                throw InputError(fname, key + ".name",
                                 fmt::format("\"{}\" is the name of {} too: every stage needs its "
                                             "own name",
                                             w.name, o.key),
                                 line_of(*t->get("name")));
        const std::string c = need_string(file, *t, "case", key,
                                          "the case file, relative to the study file's folder");
        w.case_file = fs::path(c).is_relative() ? base / c : fs::path(c);
        w.case_file = w.case_file.lexically_normal();
        if (!fs::is_regular_file(w.case_file, ec))
            throw InputError(fname, key + ".case",
                             fmt::format("file \"{}\" does not exist (relative paths are relative "
                                         "to the study file's folder)",
                                         w.case_file.string()),
                             line_of(*t->get("case")));
        if (const toml::node* n = t->get("set")) {
            const toml::array* a = n->as_array();
            if (a == nullptr)
                throw InputError(fname, key + ".set",
                                 "must be an array of \"KEY=VALUE\" strings (as --set)",
                                 line_of(*n));
            for (std::size_t j = 0; j < a->size(); ++j) {
                const auto v = a->get(j)->value<std::string>();
                if (!a->get(j)->is_string())
                    throw InputError(fname, fmt::format("{}.set.{}", key, j),
                                     "must be a \"KEY=VALUE\" string (as --set)",
                                     line_of(*a->get(j)));
                try {
                    (void)io::parse_override(*v);
                } catch (const InputError& e) {
                    throw InputError(fname, fmt::format("{}.set.{}", key, j), e.why(),
                                     line_of(*a->get(j)));
                }
                w.sets.push_back(*v);
            }
        }
        if (t->get("lifters_from")) {
            const std::string v =
                need_string(file, *t, "lifters_from", key, "\"STAGE:last\" or \"STAGE:NNN\"");
            const auto colon = v.rfind(':');
            const std::int64_t ln = line_of(*t->get("lifters_from"));
            if (colon == std::string::npos || colon == 0 || colon + 1 == v.size())
                throw InputError(fname, key + ".lifters_from",
                                 fmt::format("must be \"STAGE:last\" or \"STAGE:NNN\" (an earlier "
                                             "stage and its wear step), got \"{}\"",
                                             v),
                                 ln);
            w.from_stage = v.substr(0, colon);
            w.from_step = v.substr(colon + 1);
            if (w.from_step != "last" &&
                !std::all_of(w.from_step.begin(), w.from_step.end(),
                             [](char ch) { return ch >= '0' && ch <= '9'; }))
                throw InputError(fname, key + ".lifters_from",
                                 fmt::format("the step after ':' must be \"last\" or a wear step "
                                             "number, got \"{}\"",
                                             w.from_step),
                                 ln);
            const auto it = std::find_if(written.begin(), written.end(),
                                         [&](const Written& o) { return o.name == w.from_stage; });
            if (it == written.end()) {
                std::string earlier;
                for (const auto& o : written) earlier += (earlier.empty() ? "" : ", ") + o.name;
                throw InputError(
                    fname, key + ".lifters_from",
                    fmt::format("\"{}\" names no earlier stage (a stage chains from a stage "
                                "before it; the earlier stages are: {})",
                                w.from_stage, earlier.empty() ? "none" : earlier),
                    ln);
            }
        }
        written.push_back(std::move(w));
    }

    // the command line's --set [STAGE:]KEY=VALUE
    std::vector<std::pair<std::string, std::string>> extras; // stage ("" all), KEY=VALUE
    for (const auto& e : extra) {
        const auto eq = e.find('=');
        const auto colon = e.find(':');
        std::string stage, kv = e;
        if (colon != std::string::npos && (eq == std::string::npos || colon < eq)) {
            stage = e.substr(0, colon);
            kv = e.substr(colon + 1);
            if (std::none_of(written.begin(), written.end(),
                             [&](const Written& w) { return w.name == stage; })) {
                std::string list;
                for (const auto& w : written) list += (list.empty() ? "" : ", ") + w.name;
                throw InputError(
                    "--set", e,
                    fmt::format("\"{}\" is no stage of {} (its stages: {})", stage, fname, list));
            }
        }
        (void)io::parse_override(kv);
        extras.emplace_back(stage, kv);
    }

    // the sweep: every combination of the values, the first key slowest
    std::vector<std::vector<std::pair<std::string, std::string>>> combos{{}}; // override, name
    if (const toml::node* n = st->get("sweep")) {
        const toml::table* sw = n->as_table();
        if (sw == nullptr)
            throw InputError(fname, "study.sweep",
                             "must be a table of KEY = [values] (quote dotted keys: "
                             "\"mill.speed.rpm\" = [15.5, 16.51])",
                             line_of(*n));
        // toml++ keeps a table's keys sorted: take them in the file's order
        std::vector<std::pair<std::string, const toml::node*>> entries;
        for (const auto& [k, v] : *sw) entries.emplace_back(std::string(k.str()), &v);
        std::stable_sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) {
            const auto& pa = a.second->source().begin;
            const auto& pb = b.second->source().begin;
            return pa.line != pb.line ? pa.line < pb.line : pa.column < pb.column;
        });
        for (const auto& [key, vp] : entries) {
            const toml::node& v = *vp;
            const std::string skey = "study.sweep." + key;
            const toml::array* vals = v.as_array();
            if (vals == nullptr || vals->empty())
                throw InputError(fname, skey,
                                 "must be a non-empty array of values (quote a dotted case key: "
                                 "\"mill.speed.rpm\" = [15.5, 16.51])",
                                 line_of(v));
            if (std::find(s.sweep_keys.begin(), s.sweep_keys.end(), key) != s.sweep_keys.end())
                throw InputError(fname, skey, "given twice", line_of(v));
            s.sweep_keys.push_back(key);
            const std::string last = key.substr(key.rfind('.') + 1);
            std::vector<std::vector<std::pair<std::string, std::string>>> next;
            for (const auto& c : combos)
                for (std::size_t j = 0; j < vals->size(); ++j) {
                    const auto [ov, nm] =
                        value_text(file, fmt::format("{}.{}", skey, j), *vals->get(j));
                    try {
                        (void)io::parse_override(key + "=" + ov);
                    } catch (const InputError& e) {
                        throw InputError(fname, skey, e.why(), line_of(v));
                    }
                    auto d = c;
                    d.emplace_back(key + "=" + ov, last + name_part(nm));
                    next.push_back(std::move(d));
                }
            combos = std::move(next);
        }
    }

    // expand: stage-major, then the combinations
    for (std::size_t i = 0; i < written.size(); ++i) {
        const Written& w = written[i];
        for (std::size_t ci = 0; ci < combos.size(); ++ci) {
            StudyStage g;
            g.base = w.name;
            g.key = w.key;
            g.case_file = w.case_file;
            g.name = w.name;
            for (const auto& [ov, nm] : combos[ci]) {
                g.name += "_" + nm;
                g.sweep.push_back(ov);
            }
            g.sets = w.sets;
            g.sets.insert(g.sets.end(), g.sweep.begin(), g.sweep.end());
            for (const auto& [stage, kv] : extras)
                if (stage.empty() || stage == w.name) g.sets.push_back(kv);
            if (!w.from_stage.empty()) {
                const auto it = std::find_if(written.begin(), written.end(), [&](const Written& o) {
                    return o.name == w.from_stage;
                });
                g.from = static_cast<std::size_t>(it - written.begin()) * combos.size() + ci;
                g.from_step = w.from_step;
            }
            s.stages.push_back(std::move(g));
        }
    }
    for (std::size_t i = 0; i < s.stages.size(); ++i)
        for (std::size_t j = 0; j < i; ++j)
            if (s.stages[i].name == s.stages[j].name)
                throw InputError(fname, s.stages[i].key + ".name",
                                 fmt::format("the sweep names two stages \"{}\" ({} and {}): "
                                             "rename a stage",
                                             s.stages[i].name, s.stages[j].key, s.stages[i].key));

    // every stage's case with its overrides, before anything runs (a chained stage without
    // lifters.from: its file is written by the study)
    for (const StudyStage& g : s.stages) {
        std::vector<io::Override> o;
        for (const auto& kv : g.sets) o.push_back(io::parse_override(kv));
        try {
            const io::CaseSpec c = io::load_case(g.case_file, o);
            if (g.from && !c.lifters)
                throw InputError(g.case_file.string(), "lifters",
                                 "the case has no [lifters]: lifters_from needs a mill case "
                                 "with lifters");
        } catch (const InputError& e) {
            throw InputError(fname, g.key,
                             fmt::format("stage \"{}\": {}", g.name, std::string(e.what())));
        }
    }
    return s;
}

void print_study_plan(const Study& s, const fs::path& dir, std::ostream& out) {
    out << s.file.string() << ": \"" << s.title << "\", " << s.stages.size() << " stages into "
        << dir.string() << "\n";
    for (std::size_t i = 0; i < s.stages.size(); ++i) {
        const StudyStage& g = s.stages[i];
        out << "stage " << i + 1 << "/" << s.stages.size() << " " << g.name << ": "
            << g.case_file.filename().string();
        for (const auto& kv : g.sets) out << " --set " << kv;
        if (g.from) out << " [lifters from " << s.stages[*g.from].name << ":" << g.from_step << "]";
        std::error_code ec;
        out << (fs::is_regular_file(dir / (g.name + ".h5"), ec) ? " (a result is there)" : "")
            << "\n";
    }
}

// ---- running ------------------------------------------------------------------------------------

std::vector<StageOutcome> run_study(MPI_Comm comm, const Study& s, const StudyOptions& opt,
                                    std::ostream& log) {
    const parallel::Comm pc(comm);
    const int rank = pc.rank();
    const fs::path dir = fs::absolute(opt.dir);
    if (rank == 0) fs::create_directories(dir);
    pc.barrier();
    std::vector<StageOutcome> outcomes;
    const std::size_t n = s.stages.size();
    for (std::size_t i = 0; i < n; ++i) {
        const StudyStage& g = s.stages[i];
        const fs::path out = dir / (g.name + ".h5");
        const fs::path ckpt = checkpoint_path(out);
        const fs::path sidecar = dir / (g.name + ".stage.txt");
        std::vector<std::string> sets = g.sets;
        std::string upstream;
        if (g.from) {
            const fs::path up = dir / (s.stages[*g.from].name + ".h5");
            sets.push_back("lifters.from=" + quoted(up.string() + ":" + g.from_step));
            if (rank == 0) upstream = stored_run(up).finished;
        }
        const std::string case_text = read_text(g.case_file);
        const std::string overrides = join_lines(sets);
        // what the stage is: the case, its overrides, the result it chains from, and the build
        // that runs it (a result of another build lacks what this one writes, or differs)
        const std::string fingerprint = fmt::format(
            "case {}\n{}\n-- overrides\n{}\n-- lifters from a result finished {}\n"
            "-- millwear {} ({})\n",
            g.case_file.string(), case_text, overrides, upstream.empty() ? "(none)" : upstream,
            millwear_version(), millwear_commit());
        int state = 0; // 0 run, 1 resume, 2 skip
        if (rank == 0) {
            const StoredRun r = stored_run(out);
            const bool same_stage = read_file_text(sidecar) == fingerprint;
            std::error_code ec;
            if (r.readable && !r.failed && same_stage && r.case_text == case_text &&
                r.overrides == overrides)
                state = 2;
            else if (same_stage && fs::is_regular_file(ckpt, ec))
                state = 1;
            else {
                // another stage, or none recorded: what DIR holds of it is stale
                fs::remove(out, ec);
                fs::remove(ckpt, ec);
                std::ofstream f(sidecar, std::ios::binary);
                f << fingerprint;
                if (!f) state = -1;
            }
        }
        state = pc.broadcast(state);
        if (state < 0) // on every rank, so that none waits for the stage
            throw RunFailure(fmt::format("{}: stage \"{}\": cannot write {}", s.file.string(),
                                         g.name, sidecar.string()));
        const std::string head = fmt::format(
            "[millwear] study stage {}/{} \"{}\" ({}{})", i + 1, n, g.name,
            g.case_file.filename().string(),
            g.from ? fmt::format(", lifters from {}:{}", s.stages[*g.from].name, g.from_step)
                   : std::string());
        if (state == 2) {
            if (rank == 0)
                log << head << ": skipped, " << out.string() << " is complete\n" << std::flush;
            outcomes.push_back(StageOutcome::skipped);
            continue;
        }
        if (rank == 0)
            log << head << (state == 1 ? ": resumed from " + ckpt.string() : ": running") << "\n"
                << std::flush;
        RunOptions ro;
        ro.output = out;
        ro.progress = opt.progress;
        ro.solver = opt.solver;
        if (state == 1) ro.resume = ckpt;
        ro.provenance.command_line = opt.command_line;
        ro.provenance.overrides = sets;
        ro.provenance.case_file = g.case_file;
        ro.provenance.case_text = case_text;
        ro.provenance.started_utc = utc_now();
        try {
            std::vector<io::Override> o;
            for (const auto& kv : sets) o.push_back(io::parse_override(kv));
            const io::CaseSpec c = io::load_case(g.case_file, o);
            run_case(comm, c, ro);
        } catch (const std::exception& e) {
            throw RunFailure(fmt::format(
                "{}: stage \"{}\" ({}) failed: {}\nthe stages before it are done in {}; run the "
                "study again to go on from there{}",
                s.file.string(), g.name, g.key, e.what(), dir.string(),
                fs::exists(ckpt) ? fmt::format(" (this stage resumes from {})", ckpt.string())
                                 : std::string()));
        }
        outcomes.push_back(state == 1 ? StageOutcome::resumed : StageOutcome::ran);
    }
    if (rank == 0) write_study_tables(s, dir, log);
    pc.barrier();
    return outcomes;
}

// ---- tables
// --------------------------------------------------------------------------------------

void write_study_tables(const Study& s, const fs::path& dir, std::ostream& log) {
    Table stages, steps;
    // the load numbers of /summary the table leads with; their spreads follow each
    const std::vector<std::string> lead = {"power_W",
                                           "power_morrell_W",
                                           "torque_Nm",
                                           "power_from_dissipation_W",
                                           "toe_deg",
                                           "shoulder_deg",
                                           "energy_balance_error",
                                           "rpm",
                                           "n_particles",
                                           "filling",
                                           "free_volume_m3",
                                           "lifter_volume_m3",
                                           "start_service_hours"};
    struct MdRow {
        std::string name, sweep;
        double P, Psd, toe, toe_sd, sh, sh_sd, cang, cang_sd, bbbl, start, life, hmax;
        std::string crit;
    };
    std::vector<MdRow> md;
    for (const StudyStage& g : s.stages) {
        const fs::path out = dir / (g.name + ".h5");
        std::map<std::string, std::string> row;
        stages.set(row, "stage", g.name);
        stages.set(row, "case", g.case_file.filename().string());
        for (std::size_t k = 0; k < s.sweep_keys.size(); ++k) {
            const std::string& kv = g.sweep[k];
            stages.set(row, s.sweep_keys[k], kv.substr(kv.find('=') + 1));
        }
        stages.set(row, "lifters_from",
                   g.from ? s.stages[*g.from].name + ":" + g.from_step : std::string());
        MdRow m{g.name, "", nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, ""};
        for (const auto& kv : g.sweep) m.sweep += (m.sweep.empty() ? "" : ", ") + kv;
        std::error_code ec;
        if (!fs::is_regular_file(out, ec)) {
            stages.set(row, "result", "missing");
            stages.rows.push_back(row);
            md.push_back(m);
            continue;
        }
        const output::H5File f = output::H5File::open_read(MPI_COMM_SELF, out);
        stages.set(row, "result", out.filename().string());
        const auto summary = numeric_attrs(f, "/summary");
        std::map<std::string, double> sm(summary.begin(), summary.end());
        const auto get = [&](const std::string& k) {
            const auto it = sm.find(k);
            return it == sm.end() ? nan : it->second;
        };
        // the stage's row of the table against lifter age, each number with its spread over
        // the recording blocks (docs/output.md): a single run's /window, or the last completed
        // wear step's (the window /summary holds)
        std::string age_grp = "/window";
        if (!f.exists(age_grp) && f.exists("/wear")) {
            const auto n = std::llround(attr_num(f, "/wear", "steps"));
            age_grp = n > 0 ? fmt::format("/wear/step_{:03}", n - 1) : std::string();
        }
        const auto age_attrs = age_grp.empty() ? decltype(summary){} : numeric_attrs(f, age_grp);
        const std::map<std::string, double> age(age_attrs.begin(), age_attrs.end());
        const auto age_num = [&](const std::string& k) {
            const auto it = age.find(k);
            return it == age.end() ? nan : it->second;
        };
        const auto set_sd = [&](const std::string& k) {
            if (age.count(k + "_sd")) stages.set(row, k + "_sd", num_text(age_num(k + "_sd")));
        };
        for (const auto& k : lead) {
            if (!sm.count(k)) continue;
            stages.set(row, k, num_text(sm[k]));
            set_sd(k);
            // its spreads: toe_deg -> toe_earliest_deg, toe_latest_deg; power_W -> power_sd_W ...
            const std::string stem = k.substr(0, k.rfind('_'));
            for (const auto& [name, v] : summary)
                if (name != k && name.rfind(stem + "_", 0) == 0 && is_spread(name))
                    stages.set(row, name, num_text(v));
        }
        for (const auto& [name, v] : summary) // the other spreads the run wrote
            if (is_spread(name)) stages.set(row, name, num_text(v));
        stages.set(row, "toe_shoulder_lifters", num_text(get("toe_shoulder_lifters")));
        // the row's charge angle (the sums of its window, as its spread's), else /charge's
        const double cang = age.count("charge_angle_deg")
                                ? age_num("charge_angle_deg")
                                : attr_num(f, "/charge", "centre_of_mass_angle_deg");
        stages.set(row, "charge_angle_deg", num_text(cang));
        set_sd("charge_angle_deg");
        // the rest of the row: the velocity fit, the four energies of the window, the blocks
        for (const char* k : kAgeScalars)
            if (std::string_view(k).substr(0, 4) == "fit_" ||
                std::string_view(k).find("_J") != std::string_view::npos) {
                if (!age.count(k)) continue;
                stages.set(row, k, num_text(age_num(k)));
                set_sd(k);
            }
        if (age.count("blocks")) {
            stages.set(row, "blocks", num_text(age_num("blocks")));
            stages.set(row, "spread_from", age_grp);
        }
        // energy totals of the recorded window, by contact kind, and Table 8.5's ratios
        for (const auto& [name, v] : numeric_attrs(f, "/energy"))
            if (name.find("over") != std::string::npos ||
                name.find("recorded") != std::string::npos)
                stages.set(row, "energy_" + name, num_text(v));
        for (const auto& kind : subgroups(f, "/energy"))
            for (const auto& [name, v] : numeric_attrs(f, "/energy/" + kind))
                if (name.rfind("recorded_", 0) == 0)
                    stages.set(row, "energy_" + kind + "_" + name, num_text(v));
        // the wear life
        std::int64_t nsteps = 0;
        double life = nan, end_hours = nan, end_hmax = nan;
        std::string crit;
        if (f.exists("/wear")) {
            nsteps = static_cast<std::int64_t>(std::llround(attr_num(f, "/wear", "steps")));
            life = attr_num(f, "/wear", "life_hours");
            crit = attr_str(f, "/wear", "life_criterion");
            for (std::int64_t k = 0; k <= nsteps; ++k) {
                const std::string grp = fmt::format("/wear/step_{:03}", k);
                const auto a = numeric_attrs(f, grp);
                if (a.empty()) continue;
                std::map<std::string, std::string> sr;
                steps.set(sr, "stage", g.name);
                steps.set(sr, "step", std::to_string(k));
                for (const auto& [name, v] : a) {
                    steps.set(sr, name, num_text(v));
                    if (name == "service_hours") end_hours = v;
                    if (name == "max_height_m") end_hmax = v;
                }
                steps.rows.push_back(sr);
            }
            stages.set(row, "wear_steps", std::to_string(nsteps));
            stages.set(row, "end_service_hours", num_text(end_hours));
            stages.set(row, "end_max_height_m", num_text(end_hmax));
            stages.set(row, "life_hours", num_text(life));
            stages.set(row, "life_criterion", crit);
        }
        stages.rows.push_back(row);
        m.P = get("power_W");
        m.Psd = age_num("power_W_sd");
        m.toe = get("toe_deg");
        m.toe_sd = age_num("toe_deg_sd");
        m.sh = get("shoulder_deg");
        m.sh_sd = age_num("shoulder_deg_sd");
        m.cang = cang;
        m.cang_sd = age_num("charge_angle_deg_sd");
        m.bbbl = attr_num(f, "/energy", "ball_ball_over_ball_lifter_impact");
        m.start = get("start_service_hours");
        m.life = life;
        m.hmax = end_hmax;
        m.crit = crit;
        md.push_back(m);
    }
    stages.write_csv(dir / "study.csv");
    steps.write_csv(dir / "steps.csv");
    std::ofstream o(dir / "study.md");
    o << "# " << s.title << "\n\n"
      << "Study `" << s.file.string() << "`, " << s.stages.size() << " stages, "
      << "tables by millwear " << millwear_version() << " (git " << millwear_commit() << "), "
      << utc_now() << ". Each number is mean ± sd: the value of the stage's recorded window "
      << "(with [wear]: its last wear step's) ± the sample sd over the window's recording blocks "
      << "(output.blocks; the spread of one block's estimate, not the error of the mean, about "
      << "sd/√blocks; study.csv: NAME_sd). Power: the DEM's drive torque x omega; toe and "
      << "shoulder: the mean over the lifters; charge angle: the charge's centre of mass; bb/bl: "
      << "the ball–ball over the ball–lifter impact energy of the record; hours: the lifters' age "
      << "at the start, the life and the maximum height at the end with [wear].\n\n"
      << "| stage | sweep | power (W) | toe (°) | shoulder (°) | charge angle (°) | bb/bl impact "
         "| start (h) | life (h) | max height at end (mm) | life criterion |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& m : md) {
        // mean ± sd ("—" for a value the stage has not; the sd alone is left out where the
        // result has none, e.g. fewer than 2 blocks)
        const auto pm = [](double v, double sd, const char* spec) {
            return std::isnan(sd) || std::isnan(v) ? fmt_num(v, spec)
                                                   : fmt_num(v, spec) + " ± " + fmt_num(sd, spec);
        };
        o << "| " << m.name << " | " << (m.sweep.empty() ? "—" : m.sweep) << " | "
          << pm(m.P, m.Psd, "{:.0f}") << " | " << pm(m.toe, m.toe_sd, "{:.1f}") << " | "
          << pm(m.sh, m.sh_sd, "{:.1f}") << " | " << pm(m.cang, m.cang_sd, "{:.1f}") << " | "
          << fmt_num(m.bbbl, "{:.3g}") << " | " << fmt_num(m.start, "{:.0f}") << " | "
          << fmt_num(m.life, "{:.0f}") << " | " << fmt_num(m.hmax * 1e3, "{:.1f}") << " | "
          << (m.crit.empty() ? "—" : m.crit) << " |\n";
    }
    if (!o) throw RunFailure("cannot write " + (dir / "study.md").string());
    log << "[millwear] study: wrote " << (dir / "study.csv").string() << ", "
        << (dir / "steps.csv").string() << ", " << (dir / "study.md").string() << "\n"
        << std::flush;
}

} // namespace mw::sim
