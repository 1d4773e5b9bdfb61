// `millwear wear`: profile update from a stored energy map (see tool.hpp).
#include "millwear/wear/tool.hpp"

#include "millwear/core/error.hpp"
#include "millwear/liner/lifter_grid.hpp"
#include "millwear/optimise/solve.hpp"
#include "millwear/output/h5_reader.hpp"

#include <fmt/format.h>
#include <fmt/ostream.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

namespace mw::wear {

namespace {

std::string trim(const std::string& s) {
    const auto a = s.find_first_not_of(" \t\r");
    if (a == std::string::npos) return "";
    const auto b = s.find_last_not_of(" \t\r");
    return s.substr(a, b - a + 1);
}

std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> out;
    std::stringstream ss(line);
    std::string tok;
    while (std::getline(ss, tok, ',')) out.push_back(trim(tok));
    return out;
}

/// A CSV table of numbers with named columns.
struct Table {
    std::string file;
    std::vector<std::string> header;
    std::vector<std::vector<Real>> rows;
    std::vector<std::int64_t> lines;
    int column(const std::string& name) const {
        const auto it = std::find(header.begin(), header.end(), name);
        return it == header.end() ? -1 : static_cast<int>(it - header.begin());
    }
    bool has(const std::string& name) const { return column(name) >= 0; }
    std::vector<Real> values(const std::string& name) const {
        const int c = column(name);
        if (c < 0)
            throw InputError(
                file, name,
                fmt::format("missing column; the header has {}", fmt::join(header, ",")));
        std::vector<Real> v;
        for (const auto& r : rows) v.push_back(r[c]);
        return v;
    }
};

Table read_csv(const std::string& file) {
    std::ifstream in(file);
    if (!in) throw InputError(file, "file", "cannot be opened for reading");
    Table t;
    t.file = file;
    std::string line;
    std::int64_t ln = 0;
    while (std::getline(in, line)) {
        ++ln;
        const std::string s = trim(line);
        if (s.empty() || s[0] == '#') continue;
        auto tok = split(s);
        if (t.header.empty()) {
            t.header = tok;
            continue;
        }
        if (tok.size() != t.header.size())
            throw InputError(
                file, "row",
                fmt::format("has {} fields, the header has {}", tok.size(), t.header.size()), ln);
        std::vector<Real> row;
        for (std::size_t k = 0; k < tok.size(); ++k) {
            char* end = nullptr;
            const Real v = std::strtod(tok[k].c_str(), &end);
            if (tok[k].empty() || *end != '\0' || !std::isfinite(v))
                throw InputError(file, t.header[k],
                                 fmt::format("'{}' is not a finite number", tok[k]), ln);
            row.push_back(v);
        }
        t.rows.push_back(std::move(row));
        t.lines.push_back(ln);
    }
    if (t.header.empty() || t.rows.empty())
        throw InputError(file, "file", "needs a header line and at least one data row");
    return t;
}

/// Cell energy map: n x m, row-major.
struct EnergyMap {
    std::vector<Real> s_nodes, z_nodes; ///< empty when read from CSV
    std::vector<Real> impact, abrasion;
    int n = 0, m = 0;
};

EnergyMap read_energy_h5(const std::string& file) {
    const output::H5Reader f(file, "--energy-h5");
    EnergyMap e;
    {
        std::vector<hsize_t> ds, dz, di, da;
        e.s_nodes = f.read("/cells/s_nodes", ds);
        e.z_nodes = f.read("/cells/z_nodes", dz);
        e.impact = f.read("/cells/impact_energy", di);
        e.abrasion = f.read("/cells/abrasion_energy", da);
        if (ds.size() != 1 || dz.size() != 1 || ds[0] < 2 || dz[0] < 2)
            throw InputError(file, "/cells/s_nodes",
                             "s_nodes and z_nodes must be 1-D with >= 2 entries");
        e.n = static_cast<int>(ds[0]) - 1;
        e.m = static_cast<int>(dz[0]) - 1;
        const std::vector<hsize_t> want{ds[0] - 1, dz[0] - 1};
        if (di != want)
            throw InputError(file, "/cells/impact_energy",
                             fmt::format("shape must be [n, m] = [{}, {}]", want[0], want[1]));
        if (da != want)
            throw InputError(file, "/cells/abrasion_energy",
                             fmt::format("shape must be [n, m] = [{}, {}]", want[0], want[1]));
        // The flank energies per axial cell, when the file has them, wear the end cells.
        for (auto [name, cells] : {std::pair{"/cells/flank_impact_energy", &e.impact},
                                   std::pair{"/cells/flank_abrasion_energy", &e.abrasion}}) {
            if (!f.exists(name)) continue;
            std::vector<hsize_t> df;
            const std::vector<Real> flank = f.read(name, df);
            if (df != std::vector<hsize_t>{2, dz[0] - 1})
                throw InputError(file, name,
                                 fmt::format("shape must be [2, m] = [2, {}]", dz[0] - 1));
            *cells = with_flank_energies(*cells, flank, e.n, e.m);
        }
    }
    return e;
}

EnergyMap read_energy_csv(const std::string& file, int n, int m) {
    const Table t = read_csv(file);
    EnergyMap e;
    e.n = n;
    e.m = m;
    const auto imp = t.values("impact"), abr = t.values("abrasion");
    const std::size_t nc = static_cast<std::size_t>(n) * m;
    if (t.has("i") != t.has("j"))
        throw InputError(file, t.has("i") ? "j" : "i", "columns i and j go together");
    if (t.has("i")) {
        e.impact.assign(nc, 0.0);
        e.abrasion.assign(nc, 0.0);
        std::vector<char> seen(nc, 0);
        const auto I = t.values("i"), J = t.values("j");
        for (std::size_t r = 0; r < t.rows.size(); ++r) {
            const auto i = static_cast<long>(I[r]), j = static_cast<long>(J[r]);
            if (I[r] != static_cast<Real>(i) || i < 0 || i >= n)
                throw InputError(file, "i", fmt::format("must be an integer in [0, {}]", n - 1),
                                 t.lines[r]);
            if (J[r] != static_cast<Real>(j) || j < 0 || j >= m)
                throw InputError(file, "j", fmt::format("must be an integer in [0, {}]", m - 1),
                                 t.lines[r]);
            const auto k = static_cast<std::size_t>(i * m + j);
            if (seen[k]) throw InputError(file, "i", "cell given twice", t.lines[r]);
            seen[k] = 1;
            e.impact[k] = imp[r];
            e.abrasion[k] = abr[r];
        }
        if (std::find(seen.begin(), seen.end(), 0) != seen.end())
            throw InputError(file, "i", fmt::format("every cell of the {} x {} grid needed", n, m));
    } else {
        if (t.rows.size() != nc)
            throw InputError(file, "impact",
                             fmt::format("needs one row per cell ({} = {} x {}), got {}", nc, n, m,
                                         t.rows.size()));
        e.impact = imp;
        e.abrasion = abr;
    }
    for (std::size_t r = 0; r < e.impact.size(); ++r) {
        if (e.impact[r] < 0) throw InputError(file, "impact", "must be >= 0 (J)", t.lines[r]);
        if (e.abrasion[r] < 0) throw InputError(file, "abrasion", "must be >= 0 (J)", t.lines[r]);
    }
    return e;
}

void check_nodes(const std::vector<Real>& mine, const std::vector<Real>& h5,
                 const std::string& file, const std::string& key) {
    if (mine.size() != h5.size())
        throw InputError(
            file, key,
            fmt::format("the energy map has {} nodes, the heights {}", h5.size(), mine.size()));
    for (std::size_t k = 0; k < mine.size(); ++k)
        if (std::abs(mine[k] - h5[k]) > 1e-9 * std::max(1.0, std::abs(h5[k])))
            throw InputError(file, key,
                             fmt::format("node {} differs: heights file {} vs energy map {}", k,
                                         mine[k], h5[k]));
}

void print_report(std::ostream& out, const optimise::SolveReport& r) {
    fmt::print(out, "TAO: {} after {} iterations{}\n", r.converged_reason, r.iterations,
               r.converged ? "" : " - warning: the profile update did not converge");
    fmt::print(out,
               "S^2 = {:.6e}: volume {:.6e}, lambda {:.6e}, delta {:.6e}, alpha {:.6e}, "
               "gamma {:.6e}, beta {:.6e}, coplanarity {:.6e}\n",
               r.s2, r.term_volume, r.term_lambda, r.term_delta, r.term_alpha, r.term_gamma,
               r.term_beta, r.term_coplanarity);
    const Real rel = r.sum_V > 0 ? (r.sum_V_removed - r.sum_V) / r.sum_V : 0.0;
    fmt::print(out, "sum V = {:.6e} m^3, sum V' = {:.6e} m^3, (V' - V)/V = {:.3f} %\n", r.sum_V,
               r.sum_V_removed, 100 * rel);
    fmt::print(out, "max coplanarity residual = {:.3e} m\n", r.max_coplanarity_residual);
    if (r.nodes_at_y_min.empty())
        fmt::print(out, "no node reached y_min\n");
    else
        fmt::print(out, "{} node(s) reached y_min (replacement criterion): {}\n",
                   r.nodes_at_y_min.size(), fmt::join(r.nodes_at_y_min, " "));
}

int run_2d(const WearToolArgs& a, const liner::Profile& heights, std::ostream& out) {
    optimise::Profile2D p;
    p.s = heights.s;
    p.y = heights.h;
    const int n = static_cast<int>(p.s.size()) - 1;
    if (n < 1) throw InputError(a.heights_csv, "s", "needs >= 2 nodes");
    EnergyMap e;
    Real L = a.length_L;
    if (!a.energy_h5.empty()) {
        e = read_energy_h5(a.energy_h5);
        check_nodes(p.s, e.s_nodes, a.energy_h5, "/cells/s_nodes");
        // 2D: sum the axial cells of each circumferential cell.
        std::vector<Real> ei(n, 0.0), ea(n, 0.0);
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < e.m; ++j) {
                ei[i] += e.impact[i * e.m + j];
                ea[i] += e.abrasion[i * e.m + j];
            }
        e.impact = ei;
        e.abrasion = ea;
        if (L == 0) L = e.z_nodes.back() - e.z_nodes.front();
    } else {
        e = read_energy_csv(a.energy_csv, n, 1);
    }
    if (!(L > 0))
        throw InputError(a.energy_csv.empty() ? a.energy_h5 : a.energy_csv, "length_L",
                         fmt::format("must be > 0 (m), got {}", L));
    p.length_L = L;
    p.disc = a.disc;
    p.pivot_s = a.pivot_s;
    p.pivot_h = a.pivot_h;
    Real W = a.rate;
    if (W == 0) {
        W = calibrate_rate_for_area(p.s, p.y, e.impact, e.abrasion, a.energy_weights, L,
                                    a.target_area_fraction, a.steps);
        fmt::print(out, "calibrated rate W = {:.6e} m^3/J ({} % of the area in {} steps)\n", W,
                   100 * a.target_area_fraction, a.steps);
    }
    const auto V = wear_volumes(e.impact, e.abrasion, a.energy_weights, W);
    const auto r = optimise::solve_2d(p, V, a.weights, a.y_min, a.tao_options);
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank != 0) return 0; // every rank solved the same small problem; rank 0 reports
    print_report(out, r);
    std::ofstream o(a.output_csv);
    if (!o) throw InputError(a.output_csv, "file", "cannot be opened for writing");
    o << "s,y_old,y_new\n";
    for (int i = 0; i <= n; ++i)
        fmt::print(o, "{:.12e},{:.12e},{:.12e}\n", p.s[i], p.y[i], r.y_new[i]);
    return 0;
}

int run_3d(const WearToolArgs& a, const liner::HeightTable& t, std::ostream& out) {
    const std::vector<Real>& su = t.s;
    const std::vector<Real>& zu = t.z;
    optimise::Grid3D g;
    g.s_nodes = su;
    g.z_nodes = zu;
    const std::size_t m1 = zu.size();
    g.y = t.h;
    const int n = static_cast<int>(su.size()) - 1, m = static_cast<int>(m1) - 1;
    EnergyMap e;
    if (!a.energy_h5.empty()) {
        e = read_energy_h5(a.energy_h5);
        check_nodes(g.s_nodes, e.s_nodes, a.energy_h5, "/cells/s_nodes");
        check_nodes(g.z_nodes, e.z_nodes, a.energy_h5, "/cells/z_nodes");
    } else {
        e = read_energy_csv(a.energy_csv, n, m);
    }
    Real W = a.rate;
    if (W == 0) {
        W = calibrate_rate_for_volume(grid_volume(g.s_nodes, g.z_nodes, g.y), e.impact, e.abrasion,
                                      a.energy_weights, a.target_area_fraction, a.steps);
        fmt::print(out, "calibrated rate W = {:.6e} m^3/J ({} % of the volume in {} steps)\n", W,
                   100 * a.target_area_fraction, a.steps);
    }
    const auto V = wear_volumes(e.impact, e.abrasion, a.energy_weights, W);
    const auto r = optimise::solve_3d(MPI_COMM_WORLD, g, V, a.weights, a.y_min, a.tao_options);
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank != 0) return 0;
    print_report(out, r);
    std::ofstream o(a.output_csv);
    if (!o) throw InputError(a.output_csv, "file", "cannot be opened for writing");
    o << "s,z,y_old,y_new\n";
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= m; ++j)
            fmt::print(o, "{:.12e},{:.12e},{:.12e},{:.12e}\n", su[i], zu[j], g.y[i * m1 + j],
                       r.y_new[i * m1 + j]);
    return 0;
}

} // namespace

int wear_tool(const WearToolArgs& a, std::ostream& out) {
    int init = 0;
    MPI_Initialized(&init);
    if (!init) throw RunFailure("wear_tool: MPI is not initialised");
    if (a.heights_csv.empty())
        throw InputError("command line", "heights", "a heights CSV is needed");
    if (a.energy_csv.empty() == a.energy_h5.empty())
        throw InputError("command line", "energy",
                         "give exactly one of an energy CSV or an HDF5 result file");
    if (a.output_csv.empty()) throw InputError("command line", "output", "an output CSV is needed");
    if (a.rate < 0 || !std::isfinite(a.rate))
        throw InputError("command line", "rate",
                         fmt::format("must be >= 0 (m^3/J), got {}", a.rate));
    if (a.rate == 0 && !(a.target_area_fraction > 0 && a.target_area_fraction <= 1))
        throw InputError("command line", "target_area_fraction",
                         "without a rate, a target fraction in (0, 1] is needed");
    // The lifter-height readers of the case loader (lifters.profile, lifters.height_grid): the
    // files this tool writes are cases' profiles, and a case's profile is this tool's input.
    if (liner::is_height_table_csv(a.heights_csv)) {
        const liner::HeightTable t = liner::read_height_table_csv(a.heights_csv);
        optimise::PetscSession session(MPI_COMM_WORLD);
        return run_3d(a, t, out);
    }
    const liner::Profile p = liner::read_profile_csv(a.heights_csv);
    optimise::PetscSession session(MPI_COMM_WORLD);
    return run_2d(a, p, out);
}

int wear_tool(const WearToolArgs& a) {
    return wear_tool(a, std::cout);
}

} // namespace mw::wear
