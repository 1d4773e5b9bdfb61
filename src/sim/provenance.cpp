// Provenance of a result file (millwear/sim/provenance.hpp, docs/output.md "/provenance").
#include "millwear/sim/provenance.hpp"

#include "millwear/parallel/comm.hpp"
#include "millwear/version.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <ctime>
#include <fstream>
#include <set>
#include <sstream>
#include <unistd.h>

namespace mw::sim {

const char* millwear_version() noexcept {
    return MW_VERSION;
}
const char* millwear_commit() noexcept {
    return MW_GIT_COMMIT;
}

std::string utc_now() {
    const std::time_t t = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

std::string command_line(int argc, const char* const* argv) {
    std::string out;
    for (int i = 0; i < argc; ++i) {
        const std::string a = argv[i];
        const bool plain =
            !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyz"
                                              "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                              "0123456789-_./=:,+@%") == std::string::npos;
        if (i > 0) out.push_back(' ');
        if (plain) {
            out.append(a);
            continue;
        }
        out.push_back('\'');
        for (char ch : a) {
            if (ch == '\'')
                out.append("'\\''");
            else
                out.push_back(ch);
        }
        out.push_back('\'');
    }
    return out;
}

std::string read_text(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) return fmt::format("# {} could not be read when the run started\n", file.string());
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void write_provenance(output::H5File& f, const Provenance& p, MPI_Comm comm) {
    const parallel::Comm pc(comm);
    const int ranks = pc.size();
    // the hosts of all ranks, each rank's name on every rank
    char host[256] = {};
    if (gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "unknown");
    const std::vector<std::string> names = pc.all_gather_strings(host);
    std::set<std::string> distinct(names.begin(), names.end());
    std::string hosts;
    for (const auto& h : distinct) {
        const auto n = std::count(names.begin(), names.end(), h);
        hosts +=
            fmt::format("{}{} ({} rank{})", hosts.empty() ? "" : ", ", h, n, n == 1 ? "" : "s");
    }
    auto join = [](const std::vector<std::string>& v) {
        std::string s;
        for (const auto& x : v) s += (s.empty() ? "" : "\n") + x;
        return s;
    };
    const std::string g = "/provenance";
    f.attr(g, "millwear_version", std::string(millwear_version()));
    f.attr(g, "git_commit", std::string(millwear_commit()));
    f.attr(g, "started_utc", p.started_utc);
    f.attr(g, "finished_utc", utc_now());
    f.attr(g, "command_line", p.command_line);
    f.attr(g, "working_directory", std::filesystem::current_path().string());
    f.attr(g, "ranks", static_cast<std::int64_t>(ranks));
    f.attr(g, "host", std::string(names.front()));
    f.attr(g, "hosts", hosts);
    f.attr(g, "case_file", p.case_file.string());
    f.attr(g, "overrides", join(p.overrides));
    f.attr(g, "n_overrides", static_cast<std::int64_t>(p.overrides.size()));
    f.attr(g, "resumed_from", join(p.resume_chain));
    f.attr(g, "n_resumes", static_cast<std::int64_t>(p.resume_chain.size()));
    f.write_text(g + "/case_text", p.case_text);
    f.write_text(g + "/case_resolved", p.case_resolved);
}

} // namespace mw::sim
