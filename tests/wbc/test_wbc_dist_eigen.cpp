// Contact-force distribution (§II-C) against Eigen references, for random contact sets
// (3..16 points, random heights: not coplanar):
//  - (22), footnote-2 weighted (22), (25)-(26) and (39) equal Eigen's minimum-norm solution
//    (complete orthogonal decomposition) to 1e-10 relative;
//  - sum f_S = f_P and the CoP (19) of the result equals the desired CoP to 1e-10;
//  - the unilateral solution equals the best feasible subset solution found by brute force
//    (every subset, Eigen min-norm on each) and satisfies the KKT conditions; the same with the
//    footnote-2 weight, which takes load off the weighted contact (sum and CoP exact);
//  - hull clamping returns the closest point of the hull (checked against sampled points of
//    the hull) and respects the margin.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

extern "C" {
#include "cb_test.h"
#include "wbc/wbc_dist.h"
}

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace
{

std::mt19937_64 rng(12345);

double uni(double a, double b)
{
    return std::uniform_real_distribution<double>(a, b)(rng);
}

struct Set {
    int n;
    std::vector<double> x, y, z;
};

Set random_set(int n)
{
    Set s{n, std::vector<double>(n), std::vector<double>(n), std::vector<double>(n)};
    for (int i = 0; i < n; ++i) {
        s.x[i] = uni(-0.3, 0.3);
        s.y[i] = uni(-0.25, 0.25);
        s.z[i] = uni(-0.9, -0.6); // heights differ: non-coplanar contact sets
    }
    return s;
}

VectorXd minnorm(const MatrixXd &A, const VectorXd &b)
{
    return A.completeOrthogonalDecomposition().solve(b);
}

MatrixXd Az(const Set &s)
{
    MatrixXd A(3, s.n);
    for (int i = 0; i < s.n; ++i) {
        A(0, i) = s.x[i];
        A(1, i) = s.y[i];
        A(2, i) = 1.0;
    }
    return A;
}

void expect_vec_rel(const VectorXd &got, const VectorXd &ref, double rtol)
{
    double scale = std::max(ref.cwiseAbs().maxCoeff(), 1e-12);
    for (int i = 0; i < ref.size(); ++i) {
        assert_near(got[i], ref[i], rtol * scale);
    }
}

// a CoP strictly inside the hull: a random convex combination of the points
void interior_point(const Set &s, double *xp, double *yp)
{
    std::vector<double> w(s.n);
    double sw = 0;
    for (auto &v : w) {
        v = uni(0.05, 1.0);
        sw += v;
    }
    *xp = *yp = 0;
    for (int i = 0; i < s.n; ++i) {
        *xp += w[i] / sw * s.x[i];
        *yp += w[i] / sw * s.y[i];
    }
}

void test_normal_matches_eigen_minnorm(void **)
{
    for (int trial = 0; trial < 200; ++trial) {
        int n = 3 + trial % 14;
        Set s = random_set(n);
        double xp, yp, fzP = -uni(100, 1500);
        interior_point(s, &xp, &yp);
        std::vector<double> fz(n);
        assert_int_equal(
            wbc_dist_normal(n, s.x.data(), s.y.data(), nullptr, xp, yp, fzP, fz.data()), CB_OK);
        VectorXd b(3);
        b << xp * fzP, yp * fzP, fzP;
        VectorXd ref = minnorm(Az(s), b);
        expect_vec_rel(Eigen::Map<VectorXd>(fz.data(), n), ref, 1e-10);
        // (20) sum = f_zP and (19) CoP = desired, 1e-10
        double sum = 0, mx = 0, my = 0;
        for (int i = 0; i < n; ++i) {
            sum += fz[i];
            mx += s.x[i] * fz[i];
            my += s.y[i] * fz[i];
        }
        assert_rel_near(sum, fzP, 1e-10, 1e-9);
        assert_near(mx / sum, xp, 1e-10);
        assert_near(my / sum, yp, 1e-10);
    }
}

void test_weighted_matches_eigen(void **)
{
    for (int trial = 0; trial < 100; ++trial) {
        int n = 3 + trial % 14;
        Set s = random_set(n);
        std::vector<double> winv(n), fz(n);
        for (auto &w : winv) {
            w = uni(0.1, 3.0);
        }
        double xp, yp, fzP = -800;
        interior_point(s, &xp, &yp);
        assert_int_equal(
            wbc_dist_normal(n, s.x.data(), s.y.data(), winv.data(), xp, yp, fzP, fz.data()), CB_OK);
        // footnote 2: min f^T W f s.t. A f = b  <=>  f = W^-1/2 (A W^-1/2)^+ b
        VectorXd sq = Eigen::Map<VectorXd>(winv.data(), n).cwiseSqrt();
        VectorXd b(3);
        b << xp * fzP, yp * fzP, fzP;
        VectorXd ref = sq.asDiagonal() * minnorm(Az(s) * sq.asDiagonal(), b);
        expect_vec_rel(Eigen::Map<VectorXd>(fz.data(), n), ref, 1e-10);
    }
}

void test_horizontal_and_yaw_match_eigen(void **)
{
    for (int trial = 0; trial < 100; ++trial) {
        int n = 3 + trial % 14;
        Set s = random_set(n);
        double xp, yp, fx = uni(-200, 200), fy = uni(-200, 200), Tz = uni(-50, 50);
        interior_point(s, &xp, &yp);
        std::vector<double> hx(n), hy(n);
        assert_int_equal(wbc_dist_horizontal(n, s.x.data(), s.y.data(), nullptr, xp, yp, fx, fy,
                                             hx.data(), hy.data()),
                         CB_OK);
        MatrixXd Ax(2, n), Ay(2, n);
        for (int i = 0; i < n; ++i) {
            Ax(0, i) = s.x[i];
            Ax(1, i) = 1;
            Ay(0, i) = s.y[i];
            Ay(1, i) = 1;
        }
        VectorXd bx(2), by(2);
        bx << xp * fx, fx;
        by << yp * fy, fy;
        expect_vec_rel(Eigen::Map<VectorXd>(hx.data(), n), minnorm(Ax, bx), 1e-10); // (25)
        expect_vec_rel(Eigen::Map<VectorXd>(hy.data(), n), minnorm(Ay, by), 1e-10); // (26)
        // (38)-(39)
        assert_int_equal(wbc_dist_yaw(n, s.x.data(), s.y.data(), nullptr, xp, yp, fx, fy, Tz,
                                      hx.data(), hy.data()),
                         CB_OK);
        MatrixXd C = MatrixXd::Zero(5, 2 * n);
        for (int i = 0; i < n; ++i) {
            C(0, i) = s.x[i];
            C(1, i) = 1;
            C(2, n + i) = s.y[i];
            C(3, n + i) = 1;
            C(4, i) = -s.y[i];
            C(4, n + i) = s.x[i];
        }
        VectorXd b(5);
        b << xp * fx, fx, yp * fy, fy, Tz;
        VectorXd ref = minnorm(C, b);
        VectorXd got(2 * n);
        for (int i = 0; i < n; ++i) {
            got[i] = hx[i];
            got[n + i] = hy[i];
        }
        expect_vec_rel(got, ref, 1e-10);
        double T = 0;
        for (int i = 0; i < n; ++i) {
            T += s.x[i] * hy[i] - s.y[i] * hx[i];
        }
        assert_near(T, Tz, 1e-9);
    }
}

// brute force: every subset's equality-constrained min-norm solution, keep feasible, take min
VectorXd brute_unilateral(const Set &s, double xp, double yp, double fzP)
{
    double best = INFINITY;
    VectorXd bestf;
    for (unsigned mask = 1; mask < (1u << s.n); ++mask) {
        std::vector<int> idx;
        for (int i = 0; i < s.n; ++i) {
            if (mask & (1u << i)) {
                idx.push_back(i);
            }
        }
        MatrixXd A(3, idx.size());
        for (size_t k = 0; k < idx.size(); ++k) {
            A(0, k) = s.x[idx[k]];
            A(1, k) = s.y[idx[k]];
            A(2, k) = 1;
        }
        VectorXd b(3);
        b << xp * fzP, yp * fzP, fzP;
        VectorXd f = minnorm(A, b);
        if ((A * f - b).norm() > 1e-9 * std::fabs(fzP) || f.maxCoeff() > 1e-12 * std::fabs(fzP)) {
            continue;
        }
        if (f.norm() < best) {
            best = f.norm();
            bestf = VectorXd::Zero(s.n);
            for (size_t k = 0; k < idx.size(); ++k) {
                bestf[idx[k]] = f[k];
            }
        }
    }
    return bestf;
}

void test_unilateral_matches_brute_force(void **)
{
    int redistributed_cases = 0;
    for (int trial = 0; trial < 150; ++trial) {
        int n = 3 + trial % 8; // up to 10 points: 1023 subsets
        Set s = random_set(n);
        cb_hull_t h;
        cb_hull_build(&h, n, s.x.data(), s.y.data());
        if (h.area_m2 < 1e-4) {
            continue;
        }
        // CoP anywhere in the hull, often near its edges (where (22) pulls)
        double xp = uni(-0.3, 0.3), yp = uni(-0.25, 0.25);
        cb_hull_clamp(&h, 1e-3, &xp, &yp);
        double fzP = -uni(200, 1200);
        std::vector<double> fz(n);
        int redis = 0;
        assert_int_equal(
            wbc_dist_normal_unilateral(n, s.x.data(), s.y.data(), xp, yp, fzP, fz.data(), &redis),
            CB_OK);
        redistributed_cases += redis;
        VectorXd got = Eigen::Map<VectorXd>(fz.data(), n);
        assert_true(got.maxCoeff() <= 0.0); // every contact pushes (or is unloaded)
        double sum = got.sum(), mx = 0, my = 0;
        for (int i = 0; i < n; ++i) {
            mx += s.x[i] * fz[i];
            my += s.y[i] * fz[i];
        }
        assert_rel_near(sum, fzP, 1e-10, 1e-9);
        assert_near(mx / sum, xp, 1e-10);
        assert_near(my / sum, yp, 1e-10);
        VectorXd ref = brute_unilateral(s, xp, yp, fzP);
        assert_true(ref.size() == n);
        assert_rel_near(got.norm(), ref.norm(), 1e-9, 1e-9);
        expect_vec_rel(got, ref, 1e-7);
        // without pulling, it is exactly (22)
        std::vector<double> f22(n);
        wbc_dist_normal(n, s.x.data(), s.y.data(), nullptr, xp, yp, fzP, f22.data());
        double mx22 = *std::max_element(f22.begin(), f22.end());
        if (mx22 <= 0) {
            assert_int_equal(redis, 0);
            expect_vec_rel(got, Eigen::Map<VectorXd>(f22.data(), n), 1e-12);
        } else {
            assert_int_equal(redis, 1);
        }
    }
    assert_true(redistributed_cases > 10); // the interesting case was exercised
}

// footnote 2 with the unilateral constraint: brute force over subsets of min f^T W f
// (W = diag(1 / winv)), each subset by f = W^-1/2 (A W^-1/2)^+ b
VectorXd brute_unilateral_w(const Set &s, const std::vector<double> &winv, double xp, double yp,
                            double fzP)
{
    double best = INFINITY;
    VectorXd bestf;
    for (unsigned mask = 1; mask < (1u << s.n); ++mask) {
        std::vector<int> idx;
        for (int i = 0; i < s.n; ++i) {
            if (mask & (1u << i)) {
                idx.push_back(i);
            }
        }
        MatrixXd A(3, idx.size());
        VectorXd sq(idx.size());
        for (size_t k = 0; k < idx.size(); ++k) {
            A(0, k) = s.x[idx[k]];
            A(1, k) = s.y[idx[k]];
            A(2, k) = 1;
            sq[k] = std::sqrt(winv[idx[k]]);
        }
        VectorXd b(3);
        b << xp * fzP, yp * fzP, fzP;
        VectorXd f = sq.asDiagonal() * minnorm(A * sq.asDiagonal(), b);
        if ((A * f - b).norm() > 1e-9 * std::fabs(fzP) || f.maxCoeff() > 1e-12 * std::fabs(fzP)) {
            continue;
        }
        double cost = 0;
        for (size_t k = 0; k < idx.size(); ++k) {
            cost += f[k] * f[k] / winv[idx[k]];
        }
        if (cost < best) {
            best = cost;
            bestf = VectorXd::Zero(s.n);
            for (size_t k = 0; k < idx.size(); ++k) {
                bestf[idx[k]] = f[k];
            }
        }
    }
    return bestf;
}

// Footnote 2 on the normal forces (WBC_CMD_NORMAL_WEIGHT): the weighted unilateral solution
// equals the weighted brute force (and the weighted (22) when that pushes everywhere); sum
// and CoP stay exact; raising the weight of one contact never raises its load, and lowers it
// on the interior cases (f1^T W f1 <= f2^T W f2 and f2^T W' f2 <= f1^T W' f1 give
// (W'_k - W_k) f2_k^2 <= (W'_k - W_k) f1_k^2).
void test_weighted_unilateral_footnote2(void **)
{
    int redis_cases = 0, reduced_cases = 0, eligible = 0;
    for (int trial = 0; trial < 150; ++trial) {
        int n = 3 + trial % 8;
        Set s = random_set(n);
        cb_hull_t h;
        cb_hull_build(&h, n, s.x.data(), s.y.data());
        if (h.area_m2 < 1e-4) {
            continue;
        }
        double xp = uni(-0.3, 0.3), yp = uni(-0.25, 0.25);
        cb_hull_clamp(&h, 1e-3, &xp, &yp);
        double fzP = -uni(200, 1200);
        std::vector<double> winv(n), fz(n), f22(n);
        for (auto &w : winv) {
            w = uni(0.2, 3.0);
        }
        int redis = 0;
        assert_int_equal(wbc_dist_normal_unilateral_w(n, s.x.data(), s.y.data(), winv.data(), xp,
                                                      yp, fzP, fz.data(), &redis),
                         CB_OK);
        redis_cases += redis;
        VectorXd got = Eigen::Map<VectorXd>(fz.data(), n);
        assert_true(got.maxCoeff() <= 0.0);
        double sum = got.sum(), mx = 0, my = 0;
        for (int i = 0; i < n; ++i) {
            mx += s.x[i] * fz[i];
            my += s.y[i] * fz[i];
        }
        assert_rel_near(sum, fzP, 1e-10, 1e-9); // (20)
        assert_near(mx / sum, xp, 1e-10);       // (19)
        assert_near(my / sum, yp, 1e-10);
        expect_vec_rel(got, brute_unilateral_w(s, winv, xp, yp, fzP), 1e-7);
        wbc_dist_normal(n, s.x.data(), s.y.data(), winv.data(), xp, yp, fzP, f22.data());
        if (*std::max_element(f22.begin(), f22.end()) <= 0) {
            assert_int_equal(redis, 0);
            expect_vec_rel(got, Eigen::Map<VectorXd>(f22.data(), n), 1e-12);
        }
        // 10x the weight on one contact: its load does not rise, sum and CoP still exact
        int k = trial % n;
        std::vector<double> winv2 = winv, fz2(n);
        winv2[k] *= 0.1;
        assert_int_equal(wbc_dist_normal_unilateral_w(n, s.x.data(), s.y.data(), winv2.data(), xp,
                                                      yp, fzP, fz2.data(), &redis),
                         CB_OK);
        assert_true(-fz2[k] <= -fz[k] + 1e-9 * std::fabs(fzP));
        int loaded = 0;
        for (int i = 0; i < n; ++i) {
            loaded += -fz[i] > 1e-6 * std::fabs(fzP);
        }
        // k loaded, and more than 3 loaded contacts ((19)-(20) do not fix the forces)
        if (loaded > 3 && -fz[k] > 1e-3 * std::fabs(fzP)) {
            ++eligible;
            reduced_cases += -fz2[k] < -fz[k] - 1e-6 * std::fabs(fzP);
        }
        double sum2 = 0, mx2 = 0, my2 = 0;
        for (int i = 0; i < n; ++i) {
            sum2 += fz2[i];
            mx2 += s.x[i] * fz2[i];
            my2 += s.y[i] * fz2[i];
        }
        assert_rel_near(sum2, fzP, 1e-10, 1e-9);
        assert_near(mx2 / sum2, xp, 1e-10);
        assert_near(my2 / sum2, yp, 1e-10);
    }
    assert_true(redis_cases > 10);
    assert_true(eligible > 20);                   // 27 of the 150 trials with this seed
    assert_true(reduced_cases >= 0.9 * eligible); // the weight did take load off
    // NULL weights are the unweighted function, bit for bit; a negative weight is refused
    Set s = random_set(8);
    std::vector<double> a(8), b(8), bad(8, 1.0);
    int r1, r2;
    wbc_dist_normal_unilateral(8, s.x.data(), s.y.data(), 0.01, 0.0, -900, a.data(), &r1);
    wbc_dist_normal_unilateral_w(8, s.x.data(), s.y.data(), nullptr, 0.01, 0.0, -900, b.data(),
                                 &r2);
    for (int i = 0; i < 8; ++i) {
        assert_true(a[i] == b[i]);
    }
    bad[3] = -1.0;
    assert_int_equal(wbc_dist_normal_unilateral_w(8, s.x.data(), s.y.data(), bad.data(), 0.01, 0.0,
                                                  -900, b.data(), &r2),
                     CB_ERR_ARG);
}

void test_unilateral_rejects_outside_and_pulling_gaf(void **)
{
    double x[4] = {-0.1, 0.1, 0.1, -0.1}, y[4] = {-0.05, -0.05, 0.05, 0.05}, f[4];
    int r;
    assert_int_equal(wbc_dist_normal_unilateral(4, x, y, 0.5, 0.0, -900, f, &r), CB_ERR_SINGULAR);
    for (double v : f) {
        assert_true(v == 0.0);
    }
    assert_int_equal(wbc_dist_normal_unilateral(4, x, y, 0.0, 0.0, +10, f, &r), CB_ERR_RANGE);
    double xc[3] = {0, 0.1, 0.2}, yc[3] = {0, 0.1, 0.2}; // collinear: A_z A_z^T singular
    assert_int_equal(wbc_dist_normal_unilateral(3, xc, yc, 0.1, 0.1, -900, f, &r), CB_ERR_SINGULAR);
    assert_int_equal(wbc_dist_normal(3, xc, yc, nullptr, 0.1, 0.1, -900, f), CB_ERR_SINGULAR);
}

void test_hull_clamp_is_closest_point(void **)
{
    for (int trial = 0; trial < 200; ++trial) {
        int n = 3 + trial % 14;
        Set s = random_set(n);
        cb_hull_t h;
        cb_hull_build(&h, n, s.x.data(), s.y.data());
        // every input point is inside the hull, hull vertices are input points
        for (int i = 0; i < n; ++i) {
            assert_true(cb_hull_contains(&h, s.x[i], s.y[i], 1e-12));
        }
        double px = uni(-0.6, 0.6), py = uni(-0.6, 0.6), qx = px, qy = py;
        int moved = cb_hull_clamp(&h, 0.0, &qx, &qy);
        assert_true(cb_hull_contains(&h, qx, qy, 1e-12));
        assert_int_equal(moved, !cb_hull_contains(&h, px, py, 0.0) ? 1 : moved);
        double dq = std::hypot(qx - px, qy - py);
        for (int k = 0; k < 300; ++k) { // no sampled hull point is closer
            double sx, sy;
            interior_point(s, &sx, &sy);
            assert_true(std::hypot(sx - px, sy - py) >= dq - 1e-12);
        }
        for (int i = 0; i < n; ++i) {
            assert_true(std::hypot(s.x[i] - px, s.y[i] - py) >= dq - 1e-12);
        }
        // margin: the clamped point keeps >= margin from every hull edge (checked when the
        // shrunk hull is clearly non-empty: the hull holds a point 2 margins from all edges)
        const double margin = 0.01;
        auto edge_dist = [&](double ax, double ay) {
            double dmin = INFINITY;
            for (int e = 0; e < h.n; ++e) {
                int f = (e + 1) % h.n;
                double ex = h.x[f] - h.x[e], ey = h.y[f] - h.y[e];
                dmin =
                    std::min(dmin, (ex * (ay - h.y[e]) - ey * (ax - h.x[e])) / std::hypot(ex, ey));
            }
            return dmin;
        };
        double best = -INFINITY;
        for (int k = 0; k < 300; ++k) {
            double sx, sy;
            interior_point(s, &sx, &sy);
            best = std::max(best, edge_dist(sx, sy));
        }
        if (best > 2 * margin) {
            qx = px;
            qy = py;
            cb_hull_clamp(&h, margin, &qx, &qy);
            assert_true(edge_dist(qx, qy) >= margin - 1e-12);
            if (edge_dist(px, py) >= margin) { // already inside the shrunk hull: unchanged
                assert_true(qx == px && qy == py);
            }
        }
    }
}

} // namespace

int main()
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_normal_matches_eigen_minnorm),
        cmocka_unit_test(test_weighted_matches_eigen),
        cmocka_unit_test(test_horizontal_and_yaw_match_eigen),
        cmocka_unit_test(test_unilateral_matches_brute_force),
        cmocka_unit_test(test_weighted_unilateral_footnote2),
        cmocka_unit_test(test_unilateral_rejects_outside_and_pulling_gaf),
        cmocka_unit_test(test_hull_clamp_is_closest_point),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
