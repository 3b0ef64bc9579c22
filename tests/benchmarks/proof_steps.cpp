// The certified one-box proof, step by step, in thread CPU time (bench_proof_steps.py builds and
// runs this; not part of the library). It compiles a source tree's src/solver.cpp into itself
// (-DSOLVER_CPP=...) so that the solver's internal steps can be timed alone, and reads the poses
// that bench_proof_steps.py wrote:
//   proof_steps DATA PASSES OUT
// DATA: "m f handedness tolerance N", anchors, platform points, C, body points, then N lines of
// lengths (m), region lower (3f), region upper (3f). OUT: per pose the status and the position
// enclosure (17 digits), to compare two builds bit for bit.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <memory>
#include <vector>

#include SOLVER_CPP

using namespace cdprkit;

namespace {
double cpu_seconds() {
    timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
}  // namespace

int main(int argc, char** argv) {
    if (argc < 4) {
        std::fprintf(stderr, "usage: %s DATA PASSES OUT\n", argv[0]);
        return 2;
    }
    std::ifstream in(argv[1]);
    const int passes = std::max(1, std::atoi(argv[2]));
    int m = 0, f = 0, handedness = 0, N = 0;
    double tolerance = 0.0;
    in >> m >> f >> handedness >> tolerance >> N;
    std::vector<double> anchors(3 * m), platform(3 * m), C(m * f), body(3 * f);
    for (auto* v : {&anchors, &platform, &C, &body})
        for (double& x : *v) in >> x;
    const FKModel md = FKModel::build(m, f, anchors.data(), platform.data(), C.data(), body.data(), handedness);
    const int n = md.n;
    std::vector<double> lengths(std::size_t(N) * m);
    std::vector<Box> regions(N, Box(n));
    for (int k = 0; k < N; ++k) {
        std::vector<double> lo(n), hi(n);
        for (int i = 0; i < m; ++i) in >> lengths[std::size_t(k) * m + i];
        for (double& v : lo) in >> v;
        for (double& v : hi) in >> v;
        for (int i = 0; i < n; ++i) regions[k][i] = Interval(lo[i], hi[i]);
    }
    if (!in) {
        std::fprintf(stderr, "%s: cannot read the poses\n", argv[1]);
        return 1;
    }
    SolverParams params;  // what the certified method sets (fk/certified.py)
    params.tolerance = tolerance;
    params.fast_proof = true;
    auto report = [&](const char* name, auto step) {  // best pass, microseconds a pose
        double best = 1e300;
        for (int p = 0; p < passes; ++p) {
            const double start = cpu_seconds();
            for (int k = 0; k < N; ++k) step(k);
            best = std::min(best, (cpu_seconds() - start) / N);
        }
        std::printf("%-34s %8.2f\n", name, best * 1e6);
    };
    SolveWorkspace workspace;
    SolveResult result;
    report("solve_interval (whole)", [&](int k) { solve_interval(md, &lengths[std::size_t(k) * m], regions[k], params, workspace, result); });
    std::vector<Problem> problems(N);
    std::vector<std::unique_ptr<Prover>> provers;
    for (int k = 0; k < N; ++k) {
        problems[k] = make_problem(md, &lengths[std::size_t(k) * m], regions[k], params);
        provers.emplace_back(new Prover(problems[k], params));
    }
    std::vector<double> xt(std::size_t(N) * n), Y(std::size_t(N) * n * n);
    std::vector<Rows> rows(N);
    // The steps of the one-box fast path (decide_at_once): Newton on the model's square subsystem,
    // whose last LU gives the preconditioner, then the proof on the calibrated box (b, the test,
    // and finish: the tight box around the Newton point, its refinement, the existence check).
    report("targets (fill_problem)", [&](int k) { fill_problem(md, &lengths[std::size_t(k) * m], regions[k], params, problems[k]); });
    report("Newton + Y (model rows)", [&](int k) {
        double* x = &xt[std::size_t(k) * n];
        for (int i = 0; i < n; ++i) x[i] = regions[k][i].mid();
        provers[k]->newton_fast(x, &rows[k], &Y[std::size_t(k) * n * n]);
    });
    std::vector<KrawczykConstant> bc(N);
    report("constant term b", [&](int k) {
        krawczyk_constant(problems[k], rows[k], problems[k].targets, &xt[std::size_t(k) * n], &Y[std::size_t(k) * n * n], bc[k]);
    });
    report("Krawczyk test on the box", [&](int k) {
        Box K = krawczyk(problems[k], rows[k], regions[k], &xt[std::size_t(k) * n], &Y[std::size_t(k) * n * n], bc[k]);
        asm volatile("" ::"r"(K.data()) : "memory");
    });
    report("proof on the box (prove_domain)", [&](int k) {
        Proof q = provers[k]->prove_domain(&xt[std::size_t(k) * n], regions[k], &rows[k], &Y[std::size_t(k) * n * n]);
        asm volatile("" ::"r"(q.box.data()) : "memory");
    });
    report("greedy rows (fallback only)", [&](int k) {
        double x[max_unknowns];
        Rows r;
        for (int i = 0; i < n; ++i) x[i] = regions[k][i].mid();
        choose_square_rows(problems[k], x, r);
    });
    FILE* out = std::fopen(argv[3], "w");
    if (!out) return 1;
    for (int k = 0; k < N; ++k) {
        solve_interval(md, &lengths[std::size_t(k) * m], regions[k], params, workspace, result);
        std::fprintf(out, "%s", status_info(result.status).name);
        for (const SolutionBox& s : result.solutions)
            for (int d = 0; d < 3; ++d) std::fprintf(out, " %.17g %.17g", s.position[d].lo, s.position[d].hi);
        std::fprintf(out, "\n");
    }
    std::fclose(out);
    return 0;
}
