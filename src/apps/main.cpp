// The `millwear` command: a thin main over sim/, io/ and wear/ (docs/architecture.md §1, "apps hold
// no logic"). Exit status (README "Using it"): 0 success, 2 bad input, 1 any other failure.
#include "millwear/core/error.hpp"
#include "millwear/core/free_heap.hpp"
#include "millwear/io/case.hpp"
#include "millwear/io/templates.hpp"
#include "millwear/optimise/solve.hpp"
#include "millwear/output/mpi_io.hpp"
#include "millwear/sim/calibrate.hpp"
#include "millwear/sim/lifters.hpp"
#include "millwear/sim/provenance.hpp"
#include "millwear/sim/run.hpp"
#include "millwear/sim/study.hpp"
#include "millwear/wear/surrogate_io.hpp"
#include "millwear/wear/tool.hpp"

#include <CLI/CLI.hpp>
#include <mpi.h>

#include "profile_solver.hpp"
#include "python_tools.hpp"
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace {

int rank_of_world() {
    int r = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &r);
    return r;
}

/// The --set overrides, then `--lifters-from FILE:STEP` as lifters.from with FILE made absolute
/// (a command-line path is relative to the working folder, a case key to the case's folder).
std::vector<mw::io::Override> overrides(const std::vector<std::string>& sets,
                                        const std::string& lifters_from) {
    std::vector<mw::io::Override> o;
    for (const auto& s : sets) o.push_back(mw::io::parse_override(s));
    if (!lifters_from.empty()) {
        const auto colon = lifters_from.rfind(':');
        std::string v = lifters_from;
        if (colon != std::string::npos && colon > 0)
            v = std::filesystem::absolute(lifters_from.substr(0, colon)).string() +
                lifters_from.substr(colon);
        // a TOML string, so that the value is never read as another TOML type
        std::string quoted = "\"";
        for (char c : v)
            quoted += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
        o.push_back({"lifters.from", quoted + "\""});
    }
    return o;
}

/// The message for a first argument that names no subcommand of `app` ("millwear chek"), with
/// the nearest subcommand; empty when the first argument is an option or a subcommand.
std::string unknown_subcommand(CLI::App& app, int argc, char** argv) {
    if (argc < 2 || argv[1][0] == '-' || argv[1][0] == '\0') return {};
    const std::string word = argv[1];
    std::vector<std::string> names;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
        names.push_back(sub->get_name());
    if (std::find(names.begin(), names.end(), word) != names.end()) return {};
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    const std::string near = mw::io::closest_name(word, names);
    if (!near.empty())
        return "unknown subcommand \"" + word + "\"; did you mean \"" + near +
               "\"? (subcommands: " + list + "; millwear --help)";
    return "unknown subcommand \"" + word + "\"; the subcommands are: " + list +
           " (millwear --help)";
}

} // namespace

int main(int argc, char** argv) {
    mw::configure_heap();       // before any large block (docs/performance.md §5)
    mw::output::prefer_romio(); // before MPI_Init (docs/output.md, "MPI-IO")
    MPI_Init(&argc, &argv);
    const bool root = rank_of_world() == 0;
    int rc = 0;
    try {
        CLI::App app{"millwear: MPI-parallel DEM of dry tumbling ball mills, with lifter wear"};
        app.require_subcommand(1);
        app.set_version_flag("--version", std::string("millwear ") + mw::sim::millwear_version() +
                                              " (git " + mw::sim::millwear_commit() + ")");

        std::string case_file, out_file, resume, lifters_from;
        std::vector<std::string> sets;
        const char* from_help = "lifters from a stored wear step, RESULT.h5:STEP (STEP a number or "
                                "'last'); the same as --set lifters.from=RESULT.h5:STEP";
        bool quiet = false;
        auto* run = app.add_subcommand("run", "run a case");
        run->add_option("case", case_file, "case file (TOML)")->required();
        run->add_option("-o,--output", out_file, "result file (default: the case's output.file)");
        run->add_option("--set", sets, "override a case key: KEY=VALUE (repeatable)");
        run->add_option("--resume", resume, "continue from this checkpoint");
        run->add_option("--lifters-from", lifters_from, from_help);
        run->add_flag("-q,--quiet", quiet,
                      "no progress lines and no summary; the warnings still go to stderr");
        std::int64_t stop_after = 0;
        run->add_option("--stop-after", stop_after,
                        "write a checkpoint and stop after this many steps (batch queues)")
            ->check(CLI::PositiveNumber);
        double force_dt_fraction = 0;
        run->add_option("--force-dt-fraction", force_dt_fraction,
                        "stress tests only: run at dt = F * 2 sqrt(m_min/k_n), even beyond the "
                        "validated limit 0.5 of scene.dt_fraction (the run is then expected to "
                        "blow up and stop with exit 1)")
            ->check(CLI::PositiveNumber);

        mw::sim::CalibrationRequest cal;
        std::string cal_measured, cal_out;
        auto* calibrate = app.add_subcommand(
            "calibrate", "fit the wear law W of a liner material on one measured lifter life of "
                         "a case, and write it as a law file (TOML) that cases include with "
                         "wear.law");
        calibrate->add_option("case", case_file, "case file (TOML)")->required();
        calibrate
            ->add_option("--measured-life", cal.life_hours,
                         "operating hours at which the measured state was reached")
            ->required();
        calibrate
            ->add_option("--measured", cal_measured,
                         "the measured state: area_fraction=F or volume_fraction=F (the "
                         "fraction lost) or max_height=H (m, the highest point left)")
            ->required();
        calibrate->add_option("-o,--output", cal_out, "the law file to write (TOML)")->required();
        calibrate->add_option("--result", out_file,
                              "the calibrating run's result file (default: the case's "
                              "output.file)");
        calibrate->add_option("--trial-rate", cal.trial_W,
                              "the trial W of the run, m^3/J (any value gives the same law; "
                              "default 1e-12)");
        calibrate->add_option("--material", cal.material,
                              "the material's name in the law (default: the case's law's, else "
                              "the lifters' material)");
        calibrate->add_option("--set", sets, "override a case key: KEY=VALUE (repeatable)");
        calibrate->add_option("--lifters-from", lifters_from, from_help);
        calibrate->add_flag("-q,--quiet", quiet, "no progress lines");

        auto* check = app.add_subcommand("check", "validate a case and estimate its cost");
        check->add_option("case", case_file, "case file (TOML)")->required();
        check->add_option("--set", sets, "override a case key: KEY=VALUE (repeatable)");
        check->add_option("--lifters-from", lifters_from, from_help);

        std::string study_file, study_dir;
        std::vector<std::string> study_sets;
        bool no_figures = false, study_plan = false;
        auto* study = app.add_subcommand(
            "study", "run the stages of a study file (cases chained by lifters_from, swept over "
                     "values; restartable) and write the tables and figures comparing them "
                     "(docs/studies.md)");
        study->add_option("study", study_file, "study file (TOML)")->required();
        study
            ->add_option("-o,--output", study_dir,
                         "folder for the stages' results, study.csv, steps.csv, study.md and "
                         "the figures")
            ->required();
        study->add_option("--set", study_sets,
                          "override a case key of every stage, KEY=VALUE, or of one stage, "
                          "STAGE:KEY=VALUE (repeatable)");
        study->add_flag("-q,--quiet", quiet, "no progress lines of the stages");
        study->add_flag("--no-figures", no_figures, "the tables only (no Python tool)");
        study->add_flag("--plan", study_plan,
                        "check the study and print its stages with their overrides; run none");

        std::string profile_dir;
        auto* profile = app.add_subcommand(
            "profile", "write the case's lifter profile as read and after each of its "
                       "[[lifters.operators]] (CSV), and check each fits the mill");
        profile->add_option("case", case_file, "case file (TOML)")->required();
        profile->add_option("-o,--output", profile_dir, "folder for stage_K.csv")->required();
        profile->add_option("--set", sets, "override a case key: KEY=VALUE (repeatable)");
        profile->add_option("--lifters-from", lifters_from, from_help);

        mw::wear::WearToolArgs wa;
        std::string coplanarity = "enforce", negative = "bound", disc = "vertical";
        auto* wear = app.add_subcommand(
            "wear", "new lifter heights from heights and an energy map (thesis App. F, on TAO)");
        wear->add_option(
                "heights", wa.heights_csv,
                "heights CSV: a lifters.profile (s_mm,h_mm, ...; s,y in m; or an output of "
                "this command); 3D: a lifters.height_grid or s,z,y per node")
            ->required();
        auto* ecsv = wear->add_option("--energy-csv", wa.energy_csv,
                                      "cell energies CSV: impact,abrasion per cell");
        auto* eh5 = wear->add_option("--energy-h5", wa.energy_h5,
                                     "result file with /cells/impact_energy, abrasion_energy");
        ecsv->excludes(eh5);
        wear->add_option("-o,--output", wa.output_csv, "new heights CSV")->required();
        wear->add_option("--a-impact", wa.energy_weights.a_impact, "impact energy weight");
        wear->add_option("--a-abrasion", wa.energy_weights.a_abrasion, "abrasion energy weight");
        wear->add_option("--rate", wa.rate, "W [m^3/J]; 0: calibrate to --target-area-fraction");
        wear->add_option("--target-area-fraction", wa.target_area_fraction,
                         "area (2D) or volume (3D) fraction lost over --steps steps");
        wear->add_option("--steps", wa.steps, "wear steps of the calibration target");
        wear->add_option("--length", wa.length_L, "2D: length the energies cover [m]");
        wear->add_option("--y-min", wa.y_min, "lowest allowed height [m]");
        wear->add_option("--lambda", wa.weights.lambda, "circumferential smoothing weight");
        wear->add_option("--alpha", wa.weights.alpha, "circumferential initial-slope weight");
        wear->add_option("--beta", wa.weights.beta, "negative-wear exponent (penalty form)");
        wear->add_option("--delta", wa.weights.delta, "axial smoothing weight (3D)");
        wear->add_option("--axial-smoothing", wa.weights.axial_smoothing,
                         "grid-relative axial smoothing kappa (3D): delta + kappa ds^2 dz^4");
        wear->add_option("--gamma", wa.weights.gamma, "axial initial-slope weight (3D)");
        wear->add_option("--coplanarity", coplanarity, "enforce | penalty | off")
            ->check(CLI::IsMember({"enforce", "penalty", "off"}));
        wear->add_option("--coplanarity-weight", wa.weights.coplanarity_weight, "penalty weight");
        wear->add_option("--negative-wear", negative, "bound | penalty")
            ->check(CLI::IsMember({"bound", "penalty"}));
        wear->add_option("--discretisation", disc, "2D: vertical | radial")
            ->check(CLI::IsMember({"vertical", "radial"}));
        wear->add_option("--pivot-s", wa.pivot_s, "radial pivot s_o [m]");
        wear->add_option("--pivot-h", wa.pivot_h, "radial pivot h_o [m]");
        wear->add_option("--tao-options", wa.tao_options, "PETSc options, e.g. \"-tao_type bnls\"");

        std::vector<std::string> fit_results;
        std::string fit_out;
        auto* surrogate = app.add_subcommand(
            "surrogate", "the semi-empirical lifter-wear model of thesis Ch. 9 (docs/models.md)");
        surrogate->require_subcommand(1);
        auto* surrogate_fit = surrogate->add_subcommand(
            "fit", "fit Y = a X1^b exp(c X2) on every wear step of DEM wear results");
        surrogate_fit->add_option("results", fit_results, "result files of DEM wear runs (HDF5)")
            ->required();
        surrogate_fit->add_option("-o,--output", fit_out, "surrogate model file (TOML)")
            ->required();
        std::string init_template, init_file;
        bool init_force = false;
        std::string template_list;
        for (const auto& n : mw::io::template_names())
            template_list += (template_list.empty() ? "" : " | ") + n;
        auto* init = app.add_subcommand("init", "write a commented case file to start from");
        init->add_option("-t,--template", init_template,
                         template_list + ": a laboratory mill (Moys 2001), one ball slice of an "
                                         "industrial mill with wear, or the whole industrial "
                                         "mill in 3D (Lethabo)")
            ->required();
        init->add_option("-o,--output", init_file, "case file to write (default: TEMPLATE.toml)");
        init->add_flag("--force", init_force, "replace existing files");

        // ---- reading results: plot, report, export (Python tools, docs/output.md) ----------
        std::string result_h5, plot_dir, python, report_dir, export_what, export_csv, plot_slice;
        auto* plot = app.add_subcommand("plot", "draw the thesis' figures from a result file");
        plot->add_option("result", result_h5, "result file (HDF5)")->required();
        plot->add_option("dir", plot_dir, "folder for the PNG files")->required();
        plot->add_option("--slice", plot_slice,
                         "a slice result (one axial cell) that the 3D figures compare against");
        auto* report = app.add_subcommand(
            "report", "write a self-contained HTML report of a result (case, tables, figures)");
        report->add_option("result", result_h5, "result file (HDF5)")->required();
        report->add_option("-o,--output", report_dir, "folder for report.html")->required();
        auto* exp = app.add_subcommand("export", "write a table of a result as CSV");
        exp->add_option("result", result_h5, "result file (HDF5)")->required();
        exp->add_option("--what", export_what,
                        "lifters | cells | profiles | summary | wear | axial")
            ->required()
            ->check(CLI::IsMember({"lifters", "cells", "profiles", "summary", "wear", "axial"}));
        exp->add_option("-o,--output", export_csv, "CSV file")->required();
        for (auto* sub : {plot, report, exp, study})
            sub->add_option("--python", python,
                            "the Python to run the tool with (needs numpy, h5py, matplotlib; "
                            "default: MILLWEAR_PYTHON, else the first of python3 and "
                            "/usr/bin/python3 that has them)");

        if (const std::string bad = unknown_subcommand(app, argc, argv); !bad.empty()) {
            if (root) std::fprintf(stderr, "millwear: error: %s\n", bad.c_str());
            MPI_Finalize();
            return 2;
        }
        try {
            app.parse(argc, argv);
        } catch (const CLI::ParseError& e) {
            const int code = root ? app.exit(e) : (e.get_exit_code() == 0 ? 0 : 2);
            MPI_Finalize();
            return code == 0 ? 0 : 2;
        }

        // One PETSc session for the whole program (PETSc cannot start twice in a process),
        // started by the first profile update: the PETSc/TAO plug-in, and PETSc with the ~60
        // libraries it pulls in, are loaded only by a run with a wear step or by `wear`
        // (docs/performance.md §5: 15 MB of RSS per process). It ends before MPI_Finalize.
        mw::optimise::PetscSession petsc(MPI_COMM_WORLD, "",
                                         mw::optimise::PetscSession::Start::on_first_solve);
        if (*init) {
            const std::filesystem::path file = init_file.empty()
                                                   ? std::filesystem::path(init_template + ".toml")
                                                   : std::filesystem::path(init_file);
            if (root) {
                const auto written = mw::io::write_template(init_template, file, init_force);
                for (const auto& f : written) std::printf("wrote %s\n", f.string().c_str());
                std::printf("next: millwear check %s\n", file.string().c_str());
            }
        } else if (*wear) {
            namespace op = mw::optimise;
            wa.weights.coplanarity = coplanarity == "enforce"   ? op::Coplanarity::enforce
                                     : coplanarity == "penalty" ? op::Coplanarity::penalty
                                                                : op::Coplanarity::off;
            wa.weights.negative_wear =
                negative == "penalty" ? op::NegativeWear::penalty : op::NegativeWear::bound;
            wa.disc = disc == "radial" ? op::Discretisation::radial : op::Discretisation::vertical;
            rc = mw::wear::wear_tool(wa);
        } else if (*study) {
            const mw::sim::Study st = mw::sim::load_study(study_file, study_sets);
            if (study_plan) {
                if (root) mw::sim::print_study_plan(st, study_dir, std::cout);
            } else {
                (void)mw::optimise::tao_plugin_path(); // a stage with wear needs it: say so now
                mw::sim::StudyOptions so;
                so.dir = study_dir;
                so.progress = !quiet;
                so.solver = mw::apps::solve_profile;
                so.command_line = mw::sim::command_line(argc, argv);
                mw::sim::run_study(MPI_COMM_WORLD, st, so, std::cerr);
                if (root && !no_figures) {
                    mw::apps::PythonTool t;
                    t.script = "study_plot.py";
                    t.result = (std::filesystem::path(study_dir) / (st.stages.front().name + ".h5"))
                                   .string();
                    t.python = python;
                    t.args = {study_dir};
                    try {
                        rc = mw::apps::run_python_tool(t);
                    } catch (const mw::RunFailure& e) {
                        std::fprintf(stderr, "millwear: %s\n", e.what());
                        rc = 1;
                    }
                }
            }
        } else if (*profile) {
            const mw::io::CaseSpec c = mw::io::load_case(case_file, overrides(sets, lifters_from));
            if (!c.lifters)
                throw mw::InputError(case_file, "lifters",
                                     "the case has no [lifters] (a mill case "
                                     "with lifters is needed)");
            const mw::sim::LifterSource src = mw::sim::lifter_source(c);
            if (root) mw::sim::write_lifter_stages(c, src, profile_dir, std::cout);
        } else if (*run || *check) {
            // the case file's text as the run reads it, for the result's /provenance
            const std::string started = mw::sim::utc_now();
            const std::string case_text = *run ? mw::sim::read_text(case_file) : std::string();
            const mw::io::CaseSpec c = mw::io::load_case(case_file, overrides(sets, lifters_from));
            // A wear step needs the plug-in: say so now, not after the first window's DEM run.
            if (*run && c.wear && c.wear->steps > 0) (void)mw::optimise::tao_plugin_path();
            if (*run) {
                mw::sim::RunOptions opt;
                opt.output = out_file;
                if (!resume.empty()) opt.resume = resume;
                opt.progress = !quiet;
                opt.stop_after = stop_after;
                opt.force_dt_fraction = force_dt_fraction;
                opt.solver = mw::apps::solve_profile;
                opt.provenance.command_line = mw::sim::command_line(argc, argv);
                opt.provenance.overrides = sets;
                if (!lifters_from.empty())
                    opt.provenance.overrides.push_back("lifters.from=" + lifters_from);
                opt.provenance.case_file = case_file;
                opt.provenance.case_text = case_text;
                opt.provenance.started_utc = started;
                mw::sim::run_case(MPI_COMM_WORLD, c, opt);
            } else {
                mw::sim::check_case(MPI_COMM_WORLD, c, std::cout);
            }
        } else if (*calibrate) {
            mw::sim::parse_measured(cal_measured, cal);
            const std::string started = mw::sim::utc_now();
            const std::string case_text = mw::sim::read_text(case_file);
            const mw::io::CaseSpec c = mw::io::load_case(case_file, overrides(sets, lifters_from));
            (void)mw::optimise::tao_plugin_path();
            mw::sim::RunOptions opt;
            opt.output = out_file;
            opt.progress = !quiet;
            opt.solver = mw::apps::solve_profile;
            opt.provenance.command_line = mw::sim::command_line(argc, argv);
            opt.provenance.overrides = sets;
            opt.provenance.case_file = case_file;
            opt.provenance.case_text = case_text;
            opt.provenance.started_utc = started;
            const mw::io::WearLaw law = mw::sim::calibrate_law(MPI_COMM_WORLD, c, cal, opt);
            if (root) {
                std::ofstream f(cal_out);
                f << mw::io::wear_law_toml(law);
                if (!f) throw mw::RunFailure("cannot write the law file " + cal_out);
                std::printf("wear law \"%s\": W = %.6e m^3/J (trial W %.4g m^3/J reached %s = "
                            "%g at %.6g h; measured life %.6g h)\nwrote %s\n",
                            law.material.c_str(), law.W, law.cal_trial_W, law.cal_measured.c_str(),
                            law.cal_value, law.cal_trial_hours, law.cal_life_hours,
                            cal_out.c_str());
            }
        } else if (*surrogate_fit) {
            const std::vector<std::filesystem::path> files(fit_results.begin(), fit_results.end());
            mw::wear::surrogate_fit_tool(MPI_COMM_WORLD, files, fit_out, std::cout);
        } else if (*plot || *report || *exp) {
            if (root) {
                mw::apps::PythonTool t;
                t.result = result_h5;
                t.python = python;
                if (*plot) {
                    t.script = "millwear_plot.py";
                    t.args = {result_h5, plot_dir};
                    if (!plot_slice.empty()) {
                        t.args.push_back("--slice");
                        t.args.push_back(plot_slice);
                    }
                } else if (*report) {
                    t.script = "millwear_report.py";
                    t.args = {result_h5, report_dir};
                } else {
                    t.script = "millwear_export.py";
                    t.args = {result_h5, "--what", export_what, "-o", export_csv};
                }
                try {
                    rc = mw::apps::run_python_tool(t);
                } catch (const mw::RunFailure& e) { // no usable Python, no tool script
                    std::fprintf(stderr, "millwear: %s\n", e.what());
                    rc = 1;
                }
            }
        }
    } catch (const mw::InputError& e) {
        if (root) std::fprintf(stderr, "millwear: error: %s\n", e.what());
        rc = 2;
    } catch (const mw::RunFailure& e) {
        if (root) std::fprintf(stderr, "millwear: run stopped: %s\n", e.what());
        rc = 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "millwear: failure (rank %d): %s\n", rank_of_world(), e.what());
        MPI_Abort(MPI_COMM_WORLD, 1);
    }
    int worst = rc;
    MPI_Allreduce(&rc, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    MPI_Finalize();
    return worst;
}
