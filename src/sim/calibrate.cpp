// `millwear calibrate`: one run with a trial W to the measured state (docs/wear.md §6).
#include "millwear/sim/calibrate.hpp"

#include "millwear/core/error.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/sim/provenance.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace mw::sim {

void parse_measured(const std::string& text, CalibrationRequest& req) {
    const auto eq = text.find('=');
    const std::string kind = text.substr(0, eq);
    if (eq == std::string::npos ||
        (kind != "area_fraction" && kind != "volume_fraction" && kind != "max_height"))
        throw InputError("--measured", text,
                         "must be area_fraction=F, volume_fraction=F (the fraction lost, 0 < F "
                         "< 1) or max_height=H (the highest point left, m)");
    char* end = nullptr;
    const std::string v = text.substr(eq + 1);
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !std::isfinite(x))
        throw InputError("--measured", text, "the value after '=' must be a number");
    if (kind != "max_height" && !(x > 0 && x < 1))
        throw InputError("--measured", text, "a lost fraction must be in (0, 1)");
    req.measured = kind;
    req.value = x;
}

io::WearLaw calibrate_law(MPI_Comm comm, const io::CaseSpec& c0, const CalibrationRequest& req,
                          const RunOptions& opt0) {
    const std::string file = c0.source.string();
    if (!c0.wear || !c0.lifters)
        throw InputError(file, "wear", "millwear calibrate needs a mill case with [wear]");
    if (c0.wear->energies == io::WearEnergies::dem && !c0.is_mill())
        throw InputError(file, "mill", "millwear calibrate needs a mill case");
    if (!(req.life_hours > 0))
        throw InputError("--measured-life", fmt::format("{}", req.life_hours), "must be > 0 h");
    if (!(req.trial_W > 0))
        throw InputError("--trial-rate", fmt::format("{}", req.trial_W), "must be > 0 m^3/J");
    const parallel::Comm cm(comm);
    io::CaseSpec c = c0;
    io::WearSpec& w = *c.wear;
    io::WearLaw law;
    law.material = !req.material.empty() ? req.material
                   : w.law               ? w.law->material
                                         : c.lifters->material;
    law.a_impact = w.a_impact;
    law.a_abrasion = w.a_abrasion;
    law.W = req.trial_W;
    if (cm.rank() == 0) {
        if (w.scaling != io::WearScaling::law)
            std::fprintf(stderr,
                         "[millwear] calibrate: the case's W (%s) is replaced by the trial W = "
                         "%.4g m^3/J\n",
                         io::WearScaling::target_area_fraction == w.scaling ||
                                 io::WearScaling::target_volume_fraction == w.scaling
                             ? "its calibration on this run"
                             : "its rate",
                         req.trial_W);
        if (w.law && w.time == io::WearTime::fixed)
            std::fprintf(stderr,
                         "[millwear] calibrate: adaptive steps of at most %.4g mm in place of "
                         "the case's wear.hours_per_step (fixed hours would tie the profiles "
                         "to the trial W)\n",
                         1000 * w.max_depth_per_step);
    }
    w.law = law;
    w.scaling = io::WearScaling::law;
    w.time = io::WearTime::adaptive;
    w.life = io::LifeSpec{};
    if (req.measured == "area_fraction")
        w.life.area_fraction = req.value;
    else if (req.measured == "volume_fraction")
        w.life.volume_fraction = req.value;
    else
        w.life.max_height = req.value;
    RunOptions opt = opt0;
    const std::filesystem::path out =
        opt.output.empty() ? c.source.parent_path() / c.output.file : opt.output;
    opt.output = out;
    run_case(comm, c, opt);
    const output::H5File f = output::H5File::open_read(comm, out);
    const Real t_trial = f.attr_double("/wear", "life_hours");
    if (!std::isfinite(t_trial) || !(t_trial > 0)) {
        const std::string line = f.attr_string("/wear", "life_line");
        throw RunFailure(fmt::format("the run ({}) did not reach {} = {} in its {} wear steps "
                                     "({}); raise wear.steps (e.g. --set wear.steps=30)",
                                     out.string(), req.measured, req.value, w.steps, line));
    }
    law.W = req.trial_W * t_trial / req.life_hours;
    law.cal_case = file;
    law.cal_measured = req.measured;
    law.cal_value = req.value;
    law.cal_life_hours = req.life_hours;
    law.cal_date = utc_now();
    law.cal_commit = millwear_commit();
    law.cal_trial_W = req.trial_W;
    law.cal_trial_hours = t_trial;
    return law;
}

} // namespace mw::sim
