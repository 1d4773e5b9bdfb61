// The program's side of the PETSc/TAO plug-in (tao_plugin.hpp): finds and dlopen()s
// libmillwear_tao.so on the first need, checks its table, and forwards PetscSession, solve_2d and
// solve_3d to it. PETSc-free: nothing here includes or links PETSc.
#include "millwear/core/error.hpp"
#include "millwear/optimise/solve.hpp"

#include <fmt/format.h>

#include "tao_plugin.hpp"
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <dlfcn.h>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#ifndef MW_TAO_PLUGIN_NAME
#error "MW_TAO_PLUGIN_NAME (the plug-in's file name) is set by src/optimise/CMakeLists.txt"
#endif

namespace mw::optimise {

namespace {

namespace fs = std::filesystem;
using plugin::TaoError;

constexpr const char* kEnvVar = "MILLWEAR_TAO_PLUGIN";

struct Loaded {
    void* handle = nullptr; ///< never closed: PETSc cannot be started twice in a process
    const plugin::Table* api = nullptr;
    std::string path;
};
Loaded& loaded() {
    static Loaded l;
    return l;
}

/// The session started on_first_solve that waits for the first solve (at most one).
struct Lazy {
    bool armed = false;   ///< such a session is alive
    bool started = false; ///< and PETSc was started on its behalf
    MPI_Comm comm = MPI_COMM_NULL;
    std::string options;
};
Lazy& lazy() {
    static Lazy l;
    return l;
}

/// The places searched, in order (see tao_plugin_path() in solve.hpp).
std::vector<fs::path> candidates() {
    if (const char* env = std::getenv(kEnvVar); env && *env) return {fs::path(env)};
    std::vector<fs::path> c;
    std::error_code ec;
    const fs::path exe = fs::canonical("/proc/self/exe", ec);
    if (!ec) {
        c.push_back(exe.parent_path() / MW_TAO_PLUGIN_NAME);
#ifdef MW_TAO_PLUGIN_RELDIR
        c.push_back((exe.parent_path() / ".." / MW_TAO_PLUGIN_RELDIR / MW_TAO_PLUGIN_NAME)
                        .lexically_normal());
#endif
    }
#ifdef MW_TAO_PLUGIN_BUILD
    c.emplace_back(MW_TAO_PLUGIN_BUILD);
#endif
#ifdef MW_TAO_PLUGIN_INSTALL
    c.emplace_back(MW_TAO_PLUGIN_INSTALL);
#endif
    return c;
}

std::string what_to_do() {
    return fmt::format(
        "PETSc/TAO is needed only for the profile update (the wear step): build the plug-in "
        "(cmake --build <build dir> --target millwear_tao), install millwear with it "
        "(cmake --install), or set {} to the path of {}",
        kEnvVar, MW_TAO_PLUGIN_NAME);
}

[[noreturn]] void rethrow(const TaoError& e) {
    if (e.kind == TaoError::Kind::input) throw InputError(e.file, e.key, e.why, e.line);
    throw RunFailure(e.message.empty() ? "the PETSc/TAO plug-in failed" : e.message);
}

const plugin::Table& api() {
    Loaded& l = loaded();
    if (l.api) return *l.api;
    const std::string path = tao_plugin_path();
    dlerror();
    void* h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        const char* why = dlerror();
        throw RunFailure(fmt::format("cannot load the PETSc/TAO plug-in {}: {}. {}", path,
                                     why ? why : "dlopen failed", what_to_do()));
    }
    auto entry = reinterpret_cast<plugin::EntryFn>(dlsym(h, plugin::kEntryName));
    const plugin::Table* t = entry ? entry() : nullptr;
    std::string bad;
    if (!t)
        bad = fmt::format("it has no entry point {}", plugin::kEntryName);
    else if (t->abi_version != plugin::kAbiVersion)
        bad = fmt::format("it is of interface version {}, this program needs {}", t->abi_version,
                          plugin::kAbiVersion);
    else if (t->sizeof_table != sizeof(plugin::Table) || t->sizeof_report != sizeof(SolveReport) ||
             t->sizeof_weights != sizeof(Weights) || t->sizeof_profile != sizeof(Profile2D) ||
             t->sizeof_grid != sizeof(Grid3D) || t->sizeof_error != sizeof(TaoError))
        bad = "its data layouts differ from this program's (built from other sources)";
    if (!bad.empty()) {
        dlclose(h);
        throw RunFailure(fmt::format("{} is not the PETSc/TAO plug-in of this millwear build: {}. "
                                     "Rebuild both from one source tree. {}",
                                     path, bad, what_to_do()));
    }
    l.handle = h;
    l.api = t;
    l.path = path;
    return *t;
}

void insert(const plugin::Table& t, const std::string& options) {
    if (options.empty()) return;
    TaoError e;
    if (t.insert_options(options.c_str(), &e) != 0) rethrow(e);
}

/// Starts PETSc for the waiting on_first_solve session.
void start_lazy() {
    Lazy& z = lazy();
    const plugin::Table& t = api();
    if (!t.initialized()) {
        TaoError e;
        if (t.initialize(z.comm, &e) != 0) rethrow(e);
    }
    z.started = true;
    insert(t, z.options);
}

/// Before a solve: PETSc must be running (started now by a waiting lazy session if need be).
const plugin::Table& live() {
    if (lazy().armed && !lazy().started) start_lazy();
    if (!PetscSession::initialized())
        throw RunFailure("PETSc is not initialised: create one mw::optimise::PetscSession for the "
                         "lifetime of the program (after MPI_Init, before the first solve)");
    return *loaded().api;
}

void check_y_min(Real y_min) {
    if (!std::isfinite(y_min))
        throw InputError("objective", "y_min", fmt::format("must be finite, got {}", y_min));
}

} // namespace

std::string tao_plugin_path() {
    if (!loaded().path.empty()) return loaded().path;
    const auto c = candidates();
    for (const auto& p : c) {
        std::error_code ec;
        // absolute: dlopen() would look a bare file name up in the library path, not here
        if (fs::is_regular_file(p, ec)) return fs::absolute(p, ec).string();
    }
    if (const char* env = std::getenv(kEnvVar); env && *env)
        throw RunFailure(fmt::format("{}={}: no such file. Unset {} to search the default places, "
                                     "or point it to {}",
                                     kEnvVar, env, kEnvVar, MW_TAO_PLUGIN_NAME));
    std::string list;
    for (const auto& p : c) list += (list.empty() ? "" : ", ") + p.string();
    throw RunFailure(fmt::format("the PETSc/TAO plug-in {} was not found (searched: {}). {}",
                                 MW_TAO_PLUGIN_NAME, list.empty() ? "nowhere" : list,
                                 what_to_do()));
}

bool PetscSession::plugin_loaded() {
    return loaded().api != nullptr;
}

bool PetscSession::initialized() {
    return loaded().api && loaded().api->initialized() != 0;
}

PetscSession::PetscSession(MPI_Comm comm, const std::string& options, Start start) {
    Lazy& z = lazy();
    if (start == Start::on_first_solve) {
        if (z.armed && !z.started) { // nested in a waiting session: its options wait with it
            if (!options.empty()) z.options += " " + options;
            return;
        }
        if (z.armed || initialized()) { // PETSc is running: nested
            insert(api(), options);
            return;
        }
        z = Lazy{true, false, comm, options};
        owns_ = lazy_ = true;
        return;
    }
    if (z.armed && !z.started) start_lazy(); // started on the waiting session's behalf
    const plugin::Table& t = api();
    if (!t.initialized()) {
        TaoError e;
        if (t.initialize(comm, &e) != 0) rethrow(e);
        owns_ = true;
    }
    insert(t, options);
}

PetscSession::~PetscSession() {
    if (!owns_) return;
    const bool running = !lazy_ || lazy().started;
    if (lazy_) lazy() = Lazy{};
    if (running && loaded().api) {
        TaoError e;
        if (loaded().api->finalize(&e) != 0)
            std::fprintf(stderr, "[millwear] warning: PetscFinalize: %s\n", e.message.c_str());
    }
}

SolveReport solve_2d(const Profile2D& p, std::span<const Real> V, const Weights& w, Real y_min,
                     const std::string& tao_options) {
    validate(p, V);
    check_y_min(y_min);
    const plugin::Table& t = live();
    SolveReport r;
    TaoError e;
    if (t.solve_2d(&p, V.data(), V.size(), &w, y_min, tao_options.c_str(), &r, &e) != 0) rethrow(e);
    return r;
}

SolveReport solve_3d(MPI_Comm comm, const Grid3D& g, std::span<const Real> V, const Weights& w,
                     Real y_min, const std::string& tao_options) {
    validate(g, V);
    check_y_min(y_min);
    const plugin::Table& t = live();
    SolveReport r;
    TaoError e;
    if (t.solve_3d(comm, &g, V.data(), V.size(), &w, y_min, tao_options.c_str(), &r, &e) != 0)
        rethrow(e);
    return r;
}

} // namespace mw::optimise
