#pragma once
// The result-reading subcommands that run a Python tool (`plot`, `report`, `export`): finding a
// Python that has what the tool imports, and the tool script itself.
#include <string>
#include <vector>

namespace mw::apps {

struct PythonTool {
    std::string script;            ///< file name in tools/ ("millwear_plot.py")
    std::string result;            ///< the result file the tool reads (checked to be HDF5 first)
    std::vector<std::string> args; ///< arguments after the script
    std::string python;            ///< --python; else MILLWEAR_PYTHON; else searched
};

/// Runs the tool and returns its exit status (0 done, 2 bad input, 1 other failure).
/// mw::InputError (exit 2) when the result file is missing or not HDF5, or when the Python the
/// user chose (--python, MILLWEAR_PYTHON) lacks numpy, h5py or matplotlib; mw::RunFailure
/// (exit 1) when no Python found has them, saying what each one lacks and how to install it.
int run_python_tool(const PythonTool& t);

} // namespace mw::apps
