// PETSc/TAO driver of the profile update, built into the plug-in libmillwear_tao.so (with a copy
// of objective.cpp), which the program loads only when it solves (tao_plugin.hpp, tao_loader.cpp).
// PETSc is confined to this translation unit; every callback is noexcept and turns C++ exceptions
// into PETSc error codes, and every entry of the plug-in's table turns them into a TaoError
// (house style).
#include "millwear/core/error.hpp"
#include "millwear/optimise/solve.hpp"

#include <fmt/format.h>
#include <petsctao.h>

#include "kernels.hpp"
#include "tao_plugin.hpp"
#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <stdexcept>

namespace mw::optimise {

namespace {

void check(PetscErrorCode ierr, const char* what) {
    if (ierr != 0) throw RunFailure(fmt::format("PETSc error {} in {}", ierr, what));
}

std::string& session_options() {
    static std::string s;
    return s;
}

/// Owning PETSc handles: destroyed on every exit path.
struct VecH {
    Vec v = nullptr;
    ~VecH() { VecDestroy(&v); }
};
struct MatH {
    Mat m = nullptr;
    ~MatH() { MatDestroy(&m); }
};
struct ScatterH {
    VecScatter s = nullptr;
    ~ScatterH() { VecScatterDestroy(&s); }
};
struct ISH {
    IS is = nullptr;
    ~ISH() { ISDestroy(&is); }
};
struct TaoH {
    Tao t = nullptr;
    ~TaoH() { TaoDestroy(&t); }
};

/// Per-solve options database: our defaults, the session's options, then this solve's (later
/// ones win), pushed as the default
/// database while the object lives, so the Tao and everything it creates (KSP, line search, the
/// ALMM subsolver) read them; popped afterwards, so one solve's options never leak into the next.
class SolveOptions {
public:
    SolveOptions(const std::string& defaults, const std::string& extra) {
        check(PetscOptionsCreate(&opts_), "PetscOptionsCreate");
        if (!defaults.empty()) check(PetscOptionsInsertString(opts_, defaults.c_str()), "options");
        if (!session_options().empty())
            check(PetscOptionsInsertString(opts_, session_options().c_str()), "options");
        if (!extra.empty() && PetscOptionsInsertString(opts_, extra.c_str()) != 0) {
            PetscOptionsDestroy(&opts_);
            throw InputError("tao_options", "wear.tao_options",
                             fmt::format("not a valid PETSc options string: '{}'", extra));
        }
        check(PetscOptionsPush(opts_), "PetscOptionsPush");
    }
    ~SolveOptions() {
        PetscOptionsPop();
        PetscOptionsDestroy(&opts_);
    }
    SolveOptions(const SolveOptions&) = delete;
    SolveOptions& operator=(const SolveOptions&) = delete;

private:
    PetscOptions opts_ = nullptr;
};

/// Newton steps of TAOBNLS by a direct sparse LU of the (reduced) Hessian: the default Steihaug
/// CG needs thousands of iterations once lambda or the coplanarity penalty is stiff (19 s vs
/// 0.19 s on a 22 x 41 grid with enforced coplanarity).
constexpr const char* kDirect = "-tao_bnk_ksp_type preonly -tao_bnk_pc_type lu";

bool petsc_initialized() {
    PetscBool b = PETSC_FALSE;
    PetscInitialized(&b);
    return b == PETSC_TRUE;
}

void require_session() {
    if (!petsc_initialized())
        throw RunFailure("PETSc is not initialised: create one mw::optimise::PetscSession for the "
                         "lifetime of the program (after MPI_Init, before the first solve)");
}

void set_defaults(Tao tao) {
    check(TaoSetType(tao, TAOBQNLS), "TaoSetType");
    check(TaoSetTolerances(tao, 1e-9, 1e-14, 0.0), "TaoSetTolerances");
    check(TaoSetMaximumIterations(tao, 20000), "TaoSetMaximumIterations");
    check(TaoSetMaximumFunctionEvaluations(tao, 200000), "TaoSetMaximumFunctionEvaluations");
}

/// TAO's reason of the last solve by name; its iterations and the reason's value (> 0
/// converged, < 0 diverged, e.g. the iteration cap) through the references.
std::string reason_name(Tao tao, int& iterations, int& reason) {
    TaoConvergedReason r;
    check(TaoGetConvergedReason(tao, &r), "TaoGetConvergedReason");
    PetscInt it = 0;
    check(TaoGetIterationNumber(tao, &it), "TaoGetIterationNumber");
    iterations = static_cast<int>(it);
    reason = static_cast<int>(r);
    return TaoConvergedReasons[r];
}

/// Lower bound of node k (m): y_min, raised to the node's floor where one is given.
Real node_lower_bound(Real y_min, const std::vector<Real>& floor, std::size_t k) {
    return floor.empty() ? y_min : std::max(y_min, floor[k]);
}

void fill_terms(SolveReport& rep, const Terms& t) {
    rep.term_volume = t.volume;
    rep.term_lambda = t.lambda;
    rep.term_delta = t.delta;
    rep.term_alpha = t.alpha;
    rep.term_gamma = t.gamma;
    rep.term_beta = t.beta;
    rep.term_coplanarity = t.coplanarity;
    rep.s2 = t.total();
}

// ---- 2D -----------------------------------------------------------------------------------

struct Ctx2D {
    const detail::Problem2D* P;
};

PetscErrorCode fg_2d(Tao, Vec x, PetscReal* f, Vec g, void* ctx) noexcept {
    try {
        const auto& c = *static_cast<Ctx2D*>(ctx);
        const PetscScalar* xs = nullptr;
        PetscScalar* gs = nullptr;
        check(VecGetArrayRead(x, &xs), "VecGetArrayRead");
        check(VecGetArray(g, &gs), "VecGetArray");
        *f = detail::eval_2d(*c.P, xs, gs, nullptr);
        check(VecRestoreArray(g, &gs), "VecRestoreArray");
        check(VecRestoreArrayRead(x, &xs), "VecRestoreArrayRead");
        return std::isfinite(*f) ? 0 : PETSC_ERR_FP;
    } catch (const std::exception& e) {
        PetscPrintf(PETSC_COMM_SELF, "S^2 (2D) failed: %s\n", e.what());
        return PETSC_ERR_LIB;
    }
}

/// Hessian of the 2D S^2 by finite differences of the analytic gradient, one column colour per
/// node class i mod 5 (the Hessian has bandwidth 2: the lambda term couples i..i+2), so five
/// gradient evaluations per Hessian. Exact up to rounding for the quadratic vertical objective.
PetscErrorCode hess_2d(Tao, Vec x, Mat H, Mat, void* ctx) noexcept {
    try {
        const auto& c = *static_cast<Ctx2D*>(ctx);
        const int nn = c.P->n + 1;
        const PetscScalar* xs = nullptr;
        check(VecGetArrayRead(x, &xs), "VecGetArrayRead");
        std::vector<Real> xp(xs, xs + nn), g0(nn), g1(nn);
        check(VecRestoreArrayRead(x, &xs), "VecRestoreArrayRead");
        detail::eval_2d(*c.P, xp.data(), g0.data(), nullptr);
        constexpr int colours = 5;
        constexpr Real h = 1e-5; // thesis units (1e-7 m at the default cm)
        check(MatZeroEntries(H), "MatZeroEntries");
        for (int col = 0; col < colours; ++col) {
            std::vector<Real> xq(xp);
            for (int k = col; k < nn; k += colours) xq[k] += h;
            detail::eval_2d(*c.P, xq.data(), g1.data(), nullptr);
            for (int r = 0; r < nn; ++r) {
                const int k0 = std::max(0, r - 2);
                int k = k0 + ((col - k0) % colours + colours) % colours; // column of this colour
                if (k > std::min(nn - 1, r + 2)) continue;
                const PetscInt row = r, cl = k;
                const PetscScalar v = (g1[r] - g0[r]) / h;
                check(MatSetValues(H, 1, &row, 1, &cl, &v, INSERT_VALUES), "MatSetValues");
            }
        }
        check(MatAssemblyBegin(H, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
        check(MatAssemblyEnd(H, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
        return 0;
    } catch (const std::exception& e) {
        PetscPrintf(PETSC_COMM_SELF, "Hessian (2D) failed: %s\n", e.what());
        return PETSC_ERR_LIB;
    }
}

// ---- 3D -----------------------------------------------------------------------------------

struct Ctx3D {
    const detail::Problem3D* P;
    MPI_Comm comm;
    int j0, j1, jw0;
    Vec xw; ///< local window (Seq)
    VecScatter sc;
};

/// S^2 and its gradient on the distributed Vec: scatter the window, evaluate the terms anchored
/// on this rank's columns, sum S^2 over ranks, add the window gradient back (reverse scatter).
Real value_and_gradient_3d(Ctx3D& c, Vec x, Vec g) {
    check(VecScatterBegin(c.sc, x, c.xw, INSERT_VALUES, SCATTER_FORWARD), "scatter");
    check(VecScatterEnd(c.sc, x, c.xw, INSERT_VALUES, SCATTER_FORWARD), "scatter");
    PetscInt nw = 0;
    check(VecGetLocalSize(c.xw, &nw), "VecGetLocalSize");
    std::vector<Real> gw(static_cast<std::size_t>(nw), 0.0);
    const PetscScalar* xs = nullptr;
    check(VecGetArrayRead(c.xw, &xs), "VecGetArrayRead");
    const Real fl = detail::eval_3d(*c.P, c.j0, c.j1, c.jw0, xs, gw.data(), nullptr);
    check(VecRestoreArrayRead(c.xw, &xs), "VecRestoreArrayRead");
    Real fs = 0;
    if (MPI_Allreduce(&fl, &fs, 1, MPI_DOUBLE, MPI_SUM, c.comm) != MPI_SUCCESS)
        throw RunFailure("MPI_Allreduce failed");
    PetscScalar* ws = nullptr;
    check(VecGetArray(c.xw, &ws), "VecGetArray");
    std::copy(gw.begin(), gw.end(), ws);
    check(VecRestoreArray(c.xw, &ws), "VecRestoreArray");
    check(VecZeroEntries(g), "VecZeroEntries");
    check(VecScatterBegin(c.sc, c.xw, g, ADD_VALUES, SCATTER_REVERSE), "scatter");
    check(VecScatterEnd(c.sc, c.xw, g, ADD_VALUES, SCATTER_REVERSE), "scatter");
    return fs;
}

PetscErrorCode fg_3d(Tao, Vec x, PetscReal* f, Vec g, void* ctx) noexcept {
    try {
        *f = value_and_gradient_3d(*static_cast<Ctx3D*>(ctx), x, g);
        return std::isfinite(*f) ? 0 : PETSC_ERR_FP;
    } catch (const std::exception& e) {
        PetscPrintf(PETSC_COMM_SELF, "S^2 (3D) failed: %s\n", e.what());
        return PETSC_ERR_LIB;
    }
}

/// Hessian of the 3D S^2 by finite differences of the analytic gradient with 25 colours
/// (i mod 5, j mod 5): every term couples nodes at most two apart in i and in j, so the nodes of
/// one colour never share a Hessian row. Exact up to rounding for the quadratic objective; rows
/// are set by the rank that owns them.
PetscErrorCode hess_3d(Tao, Vec x, Mat H, Mat, void* ctx) noexcept {
    try {
        auto& c = *static_cast<Ctx3D*>(ctx);
        const int n1 = c.P->n + 1, m1 = c.P->m + 1;
        constexpr int colours = 5;
        constexpr Real h = 1e-5; // thesis units
        VecH g0, g1, xq;
        check(VecDuplicate(x, &g0.v), "VecDuplicate");
        check(VecDuplicate(x, &g1.v), "VecDuplicate");
        check(VecDuplicate(x, &xq.v), "VecDuplicate");
        value_and_gradient_3d(c, x, g0.v);
        check(MatZeroEntries(H), "MatZeroEntries");
        auto colour_of = [&](int k, int r, int limit) {
            const int k0 = std::max(0, r - 2);
            const int kk = k0 + ((k - k0) % colours + colours) % colours;
            return kk <= std::min(limit - 1, r + 2) ? kk : -1;
        };
        for (int ci = 0; ci < colours; ++ci)
            for (int cj = 0; cj < colours; ++cj) {
                check(VecCopy(x, xq.v), "VecCopy");
                PetscScalar* a = nullptr;
                check(VecGetArray(xq.v, &a), "VecGetArray");
                for (int j = c.j0; j < c.j1; ++j)
                    for (int i = 0; i < n1; ++i)
                        if (i % colours == ci && j % colours == cj) a[(j - c.j0) * n1 + i] += h;
                check(VecRestoreArray(xq.v, &a), "VecRestoreArray");
                value_and_gradient_3d(c, xq.v, g1.v);
                const PetscScalar *p0 = nullptr, *p1 = nullptr;
                check(VecGetArrayRead(g0.v, &p0), "VecGetArrayRead");
                check(VecGetArrayRead(g1.v, &p1), "VecGetArrayRead");
                for (int j = c.j0; j < c.j1; ++j) {
                    const int kj = colour_of(cj, j, m1);
                    if (kj < 0) continue;
                    for (int i = 0; i < n1; ++i) {
                        const int ki = colour_of(ci, i, n1);
                        if (ki < 0) continue;
                        const auto l = static_cast<std::size_t>((j - c.j0) * n1 + i);
                        const PetscInt row = static_cast<PetscInt>(j) * n1 + i;
                        const PetscInt col = static_cast<PetscInt>(kj) * n1 + ki;
                        const PetscScalar v = (p1[l] - p0[l]) / h;
                        check(MatSetValues(H, 1, &row, 1, &col, &v, INSERT_VALUES), "MatSetValues");
                    }
                }
                check(VecRestoreArrayRead(g1.v, &p1), "VecRestoreArrayRead");
                check(VecRestoreArrayRead(g0.v, &p0), "VecRestoreArrayRead");
            }
        check(MatAssemblyBegin(H, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
        check(MatAssemblyEnd(H, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
        return 0;
    } catch (const std::exception& e) {
        PetscPrintf(PETSC_COMM_SELF, "Hessian (3D) failed: %s\n", e.what());
        return PETSC_ERR_LIB;
    }
}

struct CtxEq {
    Mat J;
};

PetscErrorCode eq_3d(Tao, Vec x, Vec ce, void* ctx) noexcept {
    return MatMult(static_cast<CtxEq*>(ctx)->J, x, ce);
}

/// The equalities are linear: their Jacobian is the constant matrix assembled once.
PetscErrorCode eq_jac_3d(Tao, Vec, Mat, Mat, void*) noexcept {
    return 0;
}

} // namespace

// ---- solve_2d -------------------------------------------------------------------------------

namespace {

// The method of multipliers: enforced coplanarity (3D) and the node order of a radial grid.
constexpr Real kRho = 1e4;           ///< initial multiplier-method penalty (thesis units^-2)
constexpr Real kRhoMax = 1e8;        ///< largest penalty the method stiffens to
constexpr Real kCoplanarTol = 1e-10; ///< m, largest coplanarity residual accepted
constexpr Real kOrderTol = 1e-10;    ///< m, largest violation of the radial node order accepted
constexpr int kMaxOuter = 50;        ///< multiplier updates at most

constexpr Real kVolumeTol = 1e-3; ///< relative |sum V' - sum V| accepted (0.1 %)

/// The volume multiplier of Weights::conserve_volume: mu with h(mu) = sum V'(y*(mu)) - sum V = 0,
/// by secant steps between the multiplier rounds. The term mu sum V' takes mu / 2 off every
/// cell's target V, so h falls with slope -cells / 2 while no bound is in the way; the secant
/// learns the true slope, and the first guess is used where a round's other multipliers moved h
/// the wrong way.
class VolumeMultiplier {
public:
    VolumeMultiplier(bool on, Real total, int cells)
        : on_(on && total > 0)
        , total_(total)
        , slope0_(-0.5 * cells)
        , slope_(slope0_) {}
    bool on() const noexcept { return on_; }
    /// After a round with sum V' - sum V = h (thesis units): true when |h| is within the
    /// tolerance or no longer moves (the bounds hold sum V'); otherwise mu for the next round.
    bool settled(Real h, Real& mu) {
        if (!on_) return true;
        if (std::abs(h) <= kVolumeTol * total_) return true;
        if (have_prev_ && mu != mu_prev_) {
            if (std::abs(h - h_prev_) <= 1e-9 * total_) return true; // the bounds hold it
            const Real s = (h - h_prev_) / (mu - mu_prev_);
            slope_ = s < 0 && std::abs(s) > 1e-6 * std::abs(slope0_) ? s : slope0_;
        }
        have_prev_ = true;
        mu_prev_ = mu;
        h_prev_ = h;
        mu -= h / slope_;
        return false;
    }

private:
    bool on_;
    Real total_, slope0_, slope_;
    bool have_prev_ = false;
    Real mu_prev_ = 0, h_prev_ = 0;
};

/// Rounding floor of the gradient norm on N nodes of heights up to ymax (thesis units): the
/// stiff terms (weight w: a coplanarity penalty or the current rho) amplify the rounding of
/// their residuals ~ eps |y| by 2 w, summed over N nodes; gatol never asks for less.
Real gatol_floor(std::size_t nodes, Real ymax, Real stiff) {
    return std::max(1e-9,
                    10 * std::sqrt(static_cast<Real>(nodes)) * 2.2e-16 * ymax * (1 + 2 * stiff));
}

SolveReport tao_solve_2d(const Profile2D& p, std::span<const Real> V, const Weights& w, Real y_min,
                         const std::string& tao_options) {
    validate(p, V);
    if (!std::isfinite(y_min))
        throw InputError("objective", "y_min", fmt::format("must be finite, got {}", y_min));
    require_session();
    auto P = detail::make_problem(p, V, w);
    const int nn = P.n + 1;
    const Real u = w.length_unit;
    // Bounds and start (thesis units).
    std::vector<Real> lo(nn), hi(nn), x0(nn);
    int fixed = 0;
    for (int i = 0; i < nn; ++i) {
        const bool left = i > 0, right = i < P.n;
        // thesis: a node of any cell without volume is held; isolated: only a node whose
        // adjacent cells all have none
        const bool any_zero = (left && V[i - 1] == 0) || (right && V[i] == 0);
        const bool all_zero = (!left || V[i - 1] == 0) && (!right || V[i] == 0);
        const bool energised = w.fixed_nodes == FixedNodes::thesis ? !any_zero : !all_zero;
        Real depth = 0;
        int cnt = 0;
        if (left) depth += P.V[i - 1] / ((P.s[i] - P.s[i - 1]) * P.L), ++cnt;
        if (right) depth += P.V[i] / ((P.s[i + 1] - P.s[i]) * P.L), ++cnt;
        depth /= cnt;
        lo[i] = std::min(node_lower_bound(y_min, p.y_floor, i) / u, P.y0[i]);
        hi[i] = w.negative_wear == NegativeWear::bound ? P.y0[i] : PETSC_INFINITY;
        if (!energised) lo[i] = hi[i] = P.y0[i], ++fixed;
        x0[i] = std::clamp(P.y0[i] - 0.5 * depth, lo[i], std::min(hi[i], P.y0[i] + 1e30));
    }
    SolveReport rep;
    {
        SolveOptions opts(kDirect, tao_options);
        VecH x, xl, xu;
        check(VecCreateSeq(PETSC_COMM_SELF, nn, &x.v), "VecCreateSeq");
        check(VecDuplicate(x.v, &xl.v), "VecDuplicate");
        check(VecDuplicate(x.v, &xu.v), "VecDuplicate");
        PetscScalar *a = nullptr, *b = nullptr, *c = nullptr;
        check(VecGetArray(x.v, &a), "VecGetArray");
        check(VecGetArray(xl.v, &b), "VecGetArray");
        check(VecGetArray(xu.v, &c), "VecGetArray");
        std::copy(x0.begin(), x0.end(), a);
        std::copy(lo.begin(), lo.end(), b);
        std::copy(hi.begin(), hi.end(), c);
        check(VecRestoreArray(x.v, &a), "VecRestoreArray");
        check(VecRestoreArray(xl.v, &b), "VecRestoreArray");
        check(VecRestoreArray(xu.v, &c), "VecRestoreArray");
        Ctx2D ctx{&P};
        TaoH tao;
        check(TaoCreate(PETSC_COMM_SELF, &tao.t), "TaoCreate");
        set_defaults(tao.t);
        check(TaoSetSolution(tao.t, x.v), "TaoSetSolution");
        check(TaoSetVariableBounds(tao.t, xl.v, xu.v), "TaoSetVariableBounds");
        check(TaoSetObjectiveAndGradient(tao.t, nullptr, fg_2d, &ctx),
              "TaoSetObjectiveAndGradient");
        MatH H;
        check(MatCreateSeqAIJ(PETSC_COMM_SELF, nn, nn, 5, nullptr, &H.m), "MatCreateSeqAIJ");
        check(MatSetOption(H.m, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE), "MatSetOption");
        check(TaoSetHessian(tao.t, H.m, H.m, hess_2d, &ctx), "TaoSetHessian");
        check(TaoSetType(tao.t, TAOBNLS), "TaoSetType");
        check(TaoSetMaximumIterations(tao.t, 1000), "TaoSetMaximumIterations");
        // Radial: the nodes keep their order (kernels.hpp), by multipliers around the solve;
        // the volume multiplier makes sum V' = sum V (Weights::conserve_volume).
        const bool ordering = P.radial;
        Real total = 0;
        for (Real v : P.V) total += v;
        VolumeMultiplier vol(w.conserve_volume, total, P.n);
        Real ymax = 1;
        for (Real v : P.y0) ymax = std::max(ymax, std::abs(v));
        if (ordering) {
            P.rho = kRho;
            check(TaoSetTolerances(tao.t, gatol_floor(nn, ymax, P.rho), 1e-14, 0.0),
                  "TaoSetTolerances");
        }
        check(TaoSetFromOptions(tao.t), "TaoSetFromOptions");
        std::vector<Real> xf(static_cast<std::size_t>(nn));
        int outer = 0;
        Real rprev = std::numeric_limits<Real>::max();
        for (;; ++outer) {
            check(TaoSolve(tao.t), "TaoSolve");
            int it = 0;
            rep.converged_reason = reason_name(tao.t, it, rep.tao_reason);
            rep.iterations += it;
            const PetscScalar* xs = nullptr;
            check(VecGetArrayRead(x.v, &xs), "VecGetArrayRead");
            std::copy(xs, xs + nn, xf.begin());
            check(VecRestoreArrayRead(x.v, &xs), "VecRestoreArrayRead");
            Real h = -total;
            for (int i = 0; i < P.n; ++i) h += detail::removed_area_2d(P, i, xf.data()) * P.L;
            const Real res = ordering ? detail::update_order_2d(P, xf.data()) : 0.0;
            const bool held = vol.settled(h, P.vol_mult);
            if ((res * u <= kOrderTol && held) || outer >= kMaxOuter) {
                rep.converged = rep.tao_reason > 0 && res * u <= kOrderTol;
                break;
            }
            if (ordering && res > 0.25 * rprev) {
                P.rho = std::min(10 * P.rho, kRhoMax);
                check(TaoSetTolerances(tao.t, gatol_floor(nn, ymax, P.rho), 1e-14, 0.0),
                      "TaoSetTolerances");
            }
            rprev = res;
        }
        rep.multiplier_rounds = outer;
        rep.volume_shift = -0.5 * P.vol_mult * u * u * u;
        P.rho = 0; // report S^2 without the Lagrangian terms
        P.vol_mult = 0;
        Terms t;
        detail::eval_2d(P, xf.data(), nullptr, &t);
        fill_terms(rep, t);
        rep.y_new.resize(nn);
        for (int i = 0; i < nn; ++i) rep.y_new[i] = xf[i] * u;
    }
    rep.fixed_nodes = fixed;
    rep.removed = removed_volumes_2d(p, rep.y_new);
    for (Real v : V) rep.sum_V += v;
    for (Real v : rep.removed) rep.sum_V_removed += v;
    rep.volume_conserved = std::abs(rep.sum_V_removed - rep.sum_V) <= kVolumeTol * rep.sum_V;
    for (int i = 0; i < nn; ++i) {
        if (rep.y_new[i] <= y_min + 1e-9)
            rep.nodes_at_y_min.push_back(i);
        else if (!p.y_floor.empty() && rep.y_new[i] <= p.y_floor[i] + 1e-9)
            rep.nodes_at_floor.push_back(i);
    }
    return rep;
}

// ---- solve_3d ----

SolveReport tao_solve_3d(MPI_Comm comm, const Grid3D& g, std::span<const Real> V, const Weights& w,
                         Real y_min, const std::string& tao_options) {
    validate(g, V);
    if (!std::isfinite(y_min))
        throw InputError("objective", "y_min", fmt::format("must be finite, got {}", y_min));
    require_session();
    int rank = 0, size = 1;
    MPI_Comm_rank(comm, &rank);
    MPI_Comm_size(comm, &size);
    auto P = detail::make_problem(g, V, w);
    const int n = P.n, m = P.m, n1 = n + 1, m1 = m + 1;
    const bool enforce = w.coplanarity == Coplanarity::enforce;
    const bool almm = enforce && w.enforce_method == Weights::Enforce::almm;
    const bool multipliers = enforce && !almm;
    if (almm && P.radial)
        throw InputError("objective", "wear.objective.enforce_method",
                         "TAOALMM takes linear coplanarity equalities only: use the method of "
                         "multipliers (default) with the radial discretisation");
    const Real u = w.length_unit;
    const int j0 = first_column(m1, rank, size), j1 = first_column(m1, rank + 1, size);
    const int jw0 = j0, jw1 = std::min(j1 + 2, m1);
    const PetscInt nloc = static_cast<PetscInt>(n1) * (j1 - j0);

    SolveReport rep;
    {
        // ALMM: capping the penalty parameter at 1e4 keeps the BQNLS subproblems well conditioned
        // (5x faster on the test grids, residual still < 1e-9 m; see docs/wear.md).
        int csize = 1;
        MPI_Comm_size(comm, &csize);
        const std::string newton =
            std::string(kDirect) + (csize > 1 ? " -tao_bnk_pc_factor_mat_solver_type mumps" : "");
        SolveOptions opts(almm ? "-tao_almm_mu_max 1e4" : newton, tao_options);
        VecH x, xl, xu, xw, xall;
        check(VecCreateMPI(comm, nloc, PETSC_DETERMINE, &x.v), "VecCreateMPI");
        check(VecDuplicate(x.v, &xl.v), "VecDuplicate");
        check(VecDuplicate(x.v, &xu.v), "VecDuplicate");
        {
            PetscScalar *a = nullptr, *b = nullptr, *c = nullptr;
            check(VecGetArray(x.v, &a), "VecGetArray");
            check(VecGetArray(xl.v, &b), "VecGetArray");
            check(VecGetArray(xu.v, &c), "VecGetArray");
            // Start (docs/physics.md §7, "good starting values"): y' = y - depth / 2, with depth
            // the mean removal depth V / (dx dz) of the adjacent cells. With coplanarity, the depth
            // field is replaced by its additively separable part alpha_i + beta_j (row and column
            // means), so the start is coplanar wherever y is.
            std::vector<Real> D(static_cast<std::size_t>(n1) * m1, 0.0);
            // A node is held at its height (fixed) when any (thesis) or all (isolated) of its
            // adjacent cells have no volume.
            std::vector<char> energised(D.size(), 0);
            rep.fixed_nodes = 0;
            const bool thesis_rule = w.fixed_nodes == FixedNodes::thesis;
            for (int j = 0; j < m1; ++j)
                for (int i = 0; i < n1; ++i) {
                    Real depth = 0;
                    int cnt = 0;
                    bool any_zero = false, any_worn = false;
                    for (int ci = i - 1; ci <= i; ++ci)
                        for (int cj = j - 1; cj <= j; ++cj) {
                            if (ci < 0 || ci >= n || cj < 0 || cj >= m) continue;
                            (V[ci * m + cj] != 0 ? any_worn : any_zero) = true;
                            depth += P.V[ci * m + cj] /
                                     ((P.s[ci + 1] - P.s[ci]) * (P.z[cj + 1] - P.z[cj]));
                            ++cnt;
                        }
                    energised[P.col(i, j)] = thesis_rule ? !any_zero : any_worn;
                    D[P.col(i, j)] = depth / cnt;
                    rep.fixed_nodes += energised[P.col(i, j)] ? 0 : 1;
                }
            if (w.coplanarity != Coplanarity::off) {
                std::vector<Real> row(n1, 0.0), colm(m1, 0.0);
                Real all = 0;
                for (int j = 0; j < m1; ++j)
                    for (int i = 0; i < n1; ++i) {
                        row[i] += D[P.col(i, j)] / m1;
                        colm[j] += D[P.col(i, j)] / n1;
                        all += D[P.col(i, j)] / (n1 * m1);
                    }
                for (int j = 0; j < m1; ++j)
                    for (int i = 0; i < n1; ++i) D[P.col(i, j)] = row[i] + colm[j] - all;
            }
            for (int j = j0; j < j1; ++j) {
                for (int i = 0; i < n1; ++i) {
                    const Real y0 = P.y0[P.col(i, j)];
                    Real lo = std::min(
                        node_lower_bound(y_min, g.y_floor, static_cast<std::size_t>(i) * m1 + j) /
                            u,
                        y0);
                    Real hi = w.negative_wear == NegativeWear::bound ? y0 : PETSC_INFINITY;
                    if (!energised[P.col(i, j)]) lo = hi = y0;
                    const auto k = static_cast<std::size_t>((j - j0) * n1 + i);
                    b[k] = lo;
                    c[k] = hi;
                    a[k] =
                        std::clamp(y0 - 0.5 * D[P.col(i, j)], lo, std::max(lo, std::min(hi, y0)));
                }
            }
            check(VecRestoreArray(x.v, &a), "VecRestoreArray");
            check(VecRestoreArray(xl.v, &b), "VecRestoreArray");
            check(VecRestoreArray(xu.v, &c), "VecRestoreArray");
        }
        // Window scatter: global columns [jw0, jw1) -> local Seq vector.
        const PetscInt nw = static_cast<PetscInt>(n1) * std::max(0, jw1 - jw0);
        check(VecCreateSeq(PETSC_COMM_SELF, nw, &xw.v), "VecCreateSeq");
        ISH is;
        check(ISCreateStride(PETSC_COMM_SELF, nw, static_cast<PetscInt>(jw0) * n1, 1, &is.is),
              "ISCreateStride");
        ScatterH sc;
        check(VecScatterCreate(x.v, is.is, xw.v, nullptr, &sc.s), "VecScatterCreate");
        Ctx3D ctx{&P, comm, j0, j1, jw0, xw.v, sc.s};

        TaoH tao;
        check(TaoCreate(comm, &tao.t), "TaoCreate");
        set_defaults(tao.t);
        VecH ce;
        MatH J;
        CtxEq eq{nullptr};
        if (almm) {
            // Constraint rows: cell (i, j), global row j * n + i, owned with the cell column j.
            const int c0 = std::min(j0, m), c1 = std::min(j1, m);
            const PetscInt rloc = static_cast<PetscInt>(n) * (c1 - c0);
            check(VecCreateMPI(comm, rloc, PETSC_DETERMINE, &ce.v), "VecCreateMPI");
            check(MatCreateAIJ(comm, rloc, nloc, PETSC_DETERMINE, PETSC_DETERMINE, 4, nullptr, 4,
                               nullptr, &J.m),
                  "MatCreateAIJ");
            for (int j = c0; j < c1; ++j)
                for (int i = 0; i < n; ++i) {
                    const PetscInt row = static_cast<PetscInt>(j) * n + i;
                    const PetscInt cols[4] = {static_cast<PetscInt>(j) * n1 + i,
                                              static_cast<PetscInt>(j) * n1 + i + 1,
                                              static_cast<PetscInt>(j + 1) * n1 + i + 1,
                                              static_cast<PetscInt>(j + 1) * n1 + i};
                    const PetscScalar vals[4] = {1.0, -1.0, 1.0, -1.0};
                    check(MatSetValues(J.m, 1, &row, 4, cols, vals, INSERT_VALUES), "MatSetValues");
                }
            check(MatAssemblyBegin(J.m, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
            check(MatAssemblyEnd(J.m, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
            eq.J = J.m;
            check(TaoSetType(tao.t, TAOALMM), "TaoSetType");
            check(TaoSetConstraintTolerances(tao.t, 1e-11, 0.0), "TaoSetConstraintTolerances");
            check(TaoSetEqualityConstraintsRoutine(tao.t, ce.v, eq_3d, &eq),
                  "TaoSetEqualityConstraintsRoutine");
            check(TaoSetJacobianEqualityRoutine(tao.t, J.m, J.m, eq_jac_3d, &eq),
                  "TaoSetJacobianEqualityRoutine");
        }
        check(TaoSetSolution(tao.t, x.v), "TaoSetSolution");
        check(TaoSetVariableBounds(tao.t, xl.v, xu.v), "TaoSetVariableBounds");
        check(TaoSetObjectiveAndGradient(tao.t, nullptr, fg_3d, &ctx),
              "TaoSetObjectiveAndGradient");
        MatH H;
        check(MatCreateAIJ(comm, nloc, nloc, PETSC_DETERMINE, PETSC_DETERMINE, 25, nullptr, 25,
                           nullptr, &H.m),
              "MatCreateAIJ");
        check(MatSetOption(H.m, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE), "MatSetOption");
        check(TaoSetHessian(tao.t, H.m, H.m, hess_3d, &ctx), "TaoSetHessian");
        if (!almm) {
            check(TaoSetType(tao.t, TAOBNLS), "TaoSetType");
            check(TaoSetMaximumIterations(tao.t, 1000), "TaoSetMaximumIterations");
        }
        // The method of multipliers runs for enforced coplanarity and, on a radial grid, for
        // the node order (kernels.hpp), both with the one rho; the volume multiplier makes
        // sum V' = sum V (Weights::conserve_volume; not with TAOALMM).
        const bool ordering = P.radial;
        const bool al = multipliers || ordering;
        Real total = 0;
        for (Real v : P.V) total += v;
        VolumeMultiplier vol(w.conserve_volume && !almm, total, n * m);
        const bool outer_loop = al || vol.on();
        Real ymax = 1;
        for (Real v : P.y0) ymax = std::max(ymax, std::abs(v));
        const Real penalty = w.coplanarity == Coplanarity::penalty ? w.coplanarity_weight : 0.0;
        auto gatol_for = [&](Real rho) {
            return gatol_floor(static_cast<std::size_t>(n1) * m1, ymax, std::max(rho, penalty));
        };
        check(TaoSetTolerances(tao.t, gatol_for(al ? kRho : 0.0), 1e-14, 0.0), "TaoSetTolerances");
        check(TaoSetFromOptions(tao.t), "TaoSetFromOptions");
        if (al) {
            if (multipliers) P.mult.assign(static_cast<std::size_t>(n) * m, 0.0);
            P.rho = kRho;
        }
        ScatterH all;
        check(VecScatterCreateToAll(x.v, &all.s, &xall.v), "VecScatterCreateToAll");
        std::vector<Real> xf(static_cast<std::size_t>(n1) * m1);
        int outer = 0;
        Real cprev = std::numeric_limits<Real>::max();
        for (;; ++outer) {
            check(TaoSolve(tao.t), "TaoSolve");
            int it = 0;
            rep.converged_reason = reason_name(tao.t, it, rep.tao_reason);
            rep.iterations += it;
            // Gather the solution to every rank (column-major).
            check(VecScatterBegin(all.s, x.v, xall.v, INSERT_VALUES, SCATTER_FORWARD), "scatter");
            check(VecScatterEnd(all.s, x.v, xall.v, INSERT_VALUES, SCATTER_FORWARD), "scatter");
            const PetscScalar* xs = nullptr;
            check(VecGetArrayRead(xall.v, &xs), "VecGetArrayRead");
            std::copy(xs, xs + xf.size(), xf.begin());
            check(VecRestoreArrayRead(xall.v, &xs), "VecRestoreArrayRead");
            if (!outer_loop) {
                rep.converged = rep.tao_reason > 0;
                break;
            }
            // Method of multipliers: mult += rho c, until max |c| <= kCoplanarTol (m), and the
            // order multipliers until the node order holds to kOrderTol. Every rank updates from
            // the same gathered vector, so the multipliers agree everywhere.
            Real cmax = 0;
            const Real rho = P.rho;
            if (multipliers)
                for (int i = 0; i < n; ++i)
                    for (int j = 0; j < m; ++j) {
                        const Real c = detail::coplanarity_3d(P, i, j, 0, xf.data());
                        cmax = std::max(cmax, std::abs(c));
                        P.mult[i * m + j] += rho * c;
                    }
            const Real omax = detail::update_order_3d(P, xf.data());
            Real h = -total;
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < m; ++j) h += detail::removed_volume_3d(P, i, j, 0, xf.data());
            const bool held = vol.settled(h, P.vol_mult);
            if ((cmax * u <= kCoplanarTol && omax * u <= kOrderTol && held) || outer >= kMaxOuter) {
                // converged: the last inner solve did and the constraints hold to the tolerance
                rep.converged =
                    rep.tao_reason > 0 && cmax * u <= kCoplanarTol && omax * u <= kOrderTol;
                break;
            }
            // Standard augmented-Lagrangian safeguard: if the residual did not fall by 4, stiffen.
            const Real worst = std::max(cmax, omax);
            if (al && worst > 0.25 * cprev) {
                P.rho = std::min(10 * P.rho, kRhoMax);
                check(TaoSetTolerances(tao.t, gatol_for(P.rho), 1e-14, 0.0), "TaoSetTolerances");
            }
            cprev = worst;
        }
        if (outer_loop) {
            rep.multiplier_rounds = outer;
            rep.converged_reason += fmt::format(" ({} multiplier updates)", outer);
        }
        rep.volume_shift = -0.5 * P.vol_mult * u * u * u;
        P.rho = 0; // report S^2 without the Lagrangian terms
        P.vol_mult = 0;
        Terms t;
        detail::eval_3d(P, 0, m1, 0, xf.data(), nullptr, &t);
        fill_terms(rep, t);
        rep.y_new.resize(xf.size());
        for (int i = 0; i < n1; ++i)
            for (int j = 0; j < m1; ++j) rep.y_new[i * m1 + j] = xf[P.col(i, j)] * u;
    }
    rep.removed = removed_volumes_3d(g, rep.y_new);
    for (Real v : V) rep.sum_V += v;
    for (Real v : rep.removed) rep.sum_V_removed += v;
    rep.volume_conserved = std::abs(rep.sum_V_removed - rep.sum_V) <= kVolumeTol * rep.sum_V;
    rep.max_coplanarity_residual = max_coplanarity_residual(g, rep.y_new);
    for (std::size_t k = 0; k < rep.y_new.size(); ++k) {
        if (rep.y_new[k] <= y_min + 1e-9)
            rep.nodes_at_y_min.push_back(static_cast<int>(k));
        else if (!g.y_floor.empty() && rep.y_new[k] <= g.y_floor[k] + 1e-9)
            rep.nodes_at_floor.push_back(static_cast<int>(k));
    }
    return rep;
}

// ---- the plug-in's table (tao_plugin.hpp) ---------------------------------------------------

using plugin::TaoError;

/// Runs f, turning an exception into *err and a nonzero return (nothing crosses the boundary).
template <class F> int guarded(TaoError* err, F&& f) noexcept {
    try {
        f();
        return 0;
    } catch (const InputError& e) {
        err->kind = TaoError::Kind::input;
        err->file = e.file();
        err->key = e.key();
        err->why = e.why();
        err->line = e.line();
        err->message = e.what();
    } catch (const std::exception& e) {
        err->kind = TaoError::Kind::run;
        err->message = e.what();
    } catch (...) {
        err->kind = TaoError::Kind::run;
        err->message = "unknown exception in the PETSc/TAO plug-in";
    }
    return 1;
}

int p_initialized() {
    return petsc_initialized() ? 1 : 0;
}

int p_initialize(MPI_Comm comm, TaoError* err) {
    return guarded(err, [&] {
        if (petsc_initialized()) return;
        PETSC_COMM_WORLD = comm;
        check(PetscInitializeNoArguments(), "PetscInitialize");
    });
}

int p_insert_options(const char* options, TaoError* err) {
    return guarded(err, [&] {
        const std::string o = options ? options : "";
        if (o.empty()) return;
        if (PetscOptionsInsertString(nullptr, o.c_str()) != 0)
            throw InputError("tao_options", "wear.tao_options",
                             fmt::format("not a valid PETSc options string: '{}'", o));
        session_options() += " " + o;
    });
}

int p_finalize(TaoError* err) {
    return guarded(err, [&] {
        session_options().clear();
        if (petsc_initialized()) check(PetscFinalize(), "PetscFinalize");
    });
}

int p_solve_2d(const Profile2D* p, const Real* V, std::size_t nV, const Weights* w, Real y_min,
               const char* tao_options, SolveReport* out, TaoError* err) {
    return guarded(err, [&] {
        *out = tao_solve_2d(*p, std::span<const Real>(V, nV), *w, y_min,
                            tao_options ? tao_options : "");
    });
}

int p_solve_3d(MPI_Comm comm, const Grid3D* g, const Real* V, std::size_t nV, const Weights* w,
               Real y_min, const char* tao_options, SolveReport* out, TaoError* err) {
    return guarded(err, [&] {
        *out = tao_solve_3d(comm, *g, std::span<const Real>(V, nV), *w, y_min,
                            tao_options ? tao_options : "");
    });
}

constexpr plugin::Table kTable{.abi_version = plugin::kAbiVersion,
                               .sizeof_table = sizeof(plugin::Table),
                               .sizeof_report = sizeof(SolveReport),
                               .sizeof_weights = sizeof(Weights),
                               .sizeof_profile = sizeof(Profile2D),
                               .sizeof_grid = sizeof(Grid3D),
                               .sizeof_error = sizeof(TaoError),
                               .initialized = p_initialized,
                               .initialize = p_initialize,
                               .insert_options = p_insert_options,
                               .finalize = p_finalize,
                               .solve_2d = p_solve_2d,
                               .solve_3d = p_solve_3d};

} // namespace

} // namespace mw::optimise

/// The plug-in's one exported symbol (the module is built with hidden visibility).
extern "C" __attribute__((visibility("default"))) const mw::optimise::plugin::Table*
millwear_tao_plugin_v1() {
    return &mw::optimise::kTable;
}
