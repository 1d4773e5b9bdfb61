// Running the Python tools of tools/ (millwear_plot.py, millwear_report.py,
// millwear_export.py) for `millwear plot | report | export` (docs/output.md).
#include "python_tools.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>
#include <hdf5.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sys/wait.h>

#ifndef MW_TOOLS_DIR
#define MW_TOOLS_DIR ""
#endif
#ifndef MW_PYTHON
#define MW_PYTHON ""
#endif

namespace mw::apps {
namespace {

namespace fs = std::filesystem;

std::string shell_quote(const std::string& s) {
    std::string q = "'";
    for (char c : s) {
        if (c == '\'')
            q.append("'\\''");
        else
            q.push_back(c);
    }
    q.push_back('\'');
    return q;
}

/// The tool script: next to the executable, in ../share/millwear (installed), or in the source
/// tree's tools/ (build tree).
fs::path tool_path(const std::string& name) {
    std::error_code ec;
    const fs::path exe = fs::canonical("/proc/self/exe", ec);
    for (const fs::path& dir :
         {exe.parent_path(), exe.parent_path() / "../share/millwear", fs::path(MW_TOOLS_DIR)})
        if (!dir.empty() && fs::exists(dir / name)) return dir / name;
    throw RunFailure(
        fmt::format("{} not found next to {} nor in {}", name, exe.string(), MW_TOOLS_DIR));
}

/// Runs a shell command, returning its exit status and its output (stdout and stderr).
int capture(const std::string& cmd, std::string& out) {
    out.clear();
    FILE* p = popen((cmd + " 2>&1").c_str(), "r");
    if (p == nullptr) return -1;
    std::array<char, 512> buf{};
    while (std::fgets(buf.data(), static_cast<int>(buf.size()), p) != nullptr) out += buf.data();
    const int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/// "" when `python` imports numpy, h5py and matplotlib; else why not.
std::string lacks(const std::string& python) {
    std::string out;
    const int rc = capture(shell_quote(python) + " -c 'import numpy, h5py, matplotlib'", out);
    if (rc == 0) return {};
    while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
    const auto last = out.rfind('\n');
    std::string why = last == std::string::npos ? out : out.substr(last + 1);
    if (rc == 127 || why.empty()) why = "cannot be run";
    return why;
}

std::string find_python(const std::string& chosen) {
    const char* env = std::getenv("MILLWEAR_PYTHON");
    if (!chosen.empty() || (env != nullptr && *env != '\0')) {
        const std::string py = !chosen.empty() ? chosen : std::string(env);
        const std::string key = !chosen.empty() ? "--python" : "MILLWEAR_PYTHON";
        if (const std::string why = lacks(py); !why.empty())
            throw InputError(key, py,
                             fmt::format("this Python cannot run the tool: {} (it needs numpy, "
                                         "h5py and matplotlib)",
                                         why));
        return py;
    }
    std::vector<std::string> tried;
    for (const std::string& py :
         {std::string(MW_PYTHON), std::string("python3"), std::string("/usr/bin/python3")}) {
        if (py.empty()) continue;
        const std::string why = lacks(py);
        if (why.empty()) return py;
        tried.push_back(fmt::format("{}: {}", py, why));
    }
    std::string list;
    for (const auto& t : tried) list += "\n  " + t;
    throw RunFailure(fmt::format(
        "no Python with numpy, h5py and matplotlib found; tried:{}\ninstall them (Debian: "
        "apt-get install python3-numpy python3-h5py python3-matplotlib; or pip install numpy "
        "h5py matplotlib) or name a Python that has them with --python PATH or MILLWEAR_PYTHON",
        list));
}

} // namespace

int run_python_tool(const PythonTool& t) {
    if (!fs::exists(t.result)) throw InputError(t.result, "result", "file not found");
    htri_t is_hdf5 = 0;
    H5E_BEGIN_TRY {
        is_hdf5 = H5Fis_hdf5(t.result.c_str());
    }
    H5E_END_TRY;
    if (is_hdf5 <= 0) throw InputError(t.result, "result", "not an HDF5 file (a millwear result)");
    const fs::path script = tool_path(t.script);
    const std::string python = find_python(t.python);
    std::string cmd = shell_quote(python) + " " + shell_quote(script.string());
    for (const auto& a : t.args) {
        cmd.push_back(' ');
        cmd.append(shell_quote(a));
    }
    std::fflush(stdout);
    const int st = std::system(cmd.c_str());
    if (st == -1 || !WIFEXITED(st)) return 1;
    const int rc = WEXITSTATUS(st);
    return rc == 0 ? 0 : rc == 2 ? 2 : 1;
}

} // namespace mw::apps
