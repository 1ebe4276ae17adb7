// bench_wbc_pinocchio: the peer a user would reach for. Pinocchio (PyPI `pin`, C++ API) on
// the same URDF computes tau = sum_i (J_Si - J_C)^T f_Si over the 8 sole corners through its
// frame Jacobians and CoM Jacobian (forwardKinematics + jacobianCenterOfMass, which fills
// the joint Jacobians, + updateFramePlacements + getFrameJacobian x8 + products), and generalized
// gravity (RNEA); the same run times the whole wbc_step and prints the ratios. Run by `make bench`.
// The headline ratio (Pinocchio J^T f / whole wbc_step) is measured pairwise so it holds on a
// noisy machine: the two alternate in small blocks (A B A B ...), each pair gives one ratio
// of block medians, and the median (and quartiles) of those ratios is reported.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>

extern "C" {
#include "bench_wbc_common.h"
}

namespace
{
constexpr int kWarm = 2000, kRun = 20000;
constexpr int kPairs = 200, kBlock = 100; // pairwise A/B: 200 pairs of 100-call blocks
std::vector<double> g_t(kRun);

double med_p99(std::vector<double> &v, double *p99)
{
    std::sort(v.begin(), v.end());
    *p99 = v[static_cast<size_t>(0.99 * (v.size() - 1))];
    return v[v.size() / 2];
}
} // namespace

int main(int argc, char **argv)
{
    std::string urdf = argc > 1 ? argv[1] : "proto/model/cb.urdf";
    pinocchio::Model model;
    pinocchio::urdf::buildModel(urdf, pinocchio::JointModelFreeFlyer(), model);
    std::vector<pinocchio::FrameIndex> fids;
    for (int c = 0; c < CB_N_CONTACTS; ++c) {
        const char *link = cb_links[cb_contacts[c].link].name;
        pinocchio::FrameIndex body = model.getFrameId(link);
        const pinocchio::Frame &bf = model.frames[body];
        pinocchio::SE3 pl(Eigen::Matrix3d::Identity(),
                          Eigen::Vector3d(cb_contacts[c].pos_m[0], cb_contacts[c].pos_m[1],
                                          cb_contacts[c].pos_m[2]));
        fids.push_back(model.addFrame(pinocchio::Frame(std::string(cb_contacts[c].name) + "_pt",
                                                       bf.parentJoint, body, bf.placement * pl,
                                                       pinocchio::OP_FRAME)));
    }
    pinocchio::Data data(model);
    std::vector<int> vidx(CB_N_JOINTS), qidx(CB_N_JOINTS);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        auto id = model.getJointId(cb_joints[j].name);
        vidx[j] = model.joints[id].idx_v();
        qidx[j] = model.joints[id].idx_q();
    }
    Eigen::VectorXd q = pinocchio::neutral(model), tau(model.nv);
    pinocchio::Data::Matrix6x J(6, model.nv);
    Eigen::Vector3d f(0, 0, -CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2 / CB_N_CONTACTS);
    double fw[CB_N_JOINTS];
    volatile double sink = 0;

    // --- Pinocchio: tau = sum (J_Si - J_C)^T f_Si, 8 sole corners ----------------------------
    auto pin_jtf = [&](int i) {
        bench_posture(fw, i);
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            q[qidx[j]] = fw[j];
        }
        double t0 = bench_now_ns();
        // cheapest Pinocchio sequence: one kinematics pass, the CoM Jacobian (which also
        // fills the joint Jacobians), frame placements, 8 frame Jacobians, no temporaries
        pinocchio::forwardKinematics(model, data, q);
        pinocchio::jacobianCenterOfMass(model, data, false);
        pinocchio::updateFramePlacements(model, data);
        tau.setZero();
        Eigen::Vector3d fsum = Eigen::Vector3d::Zero();
        for (auto fid : fids) {
            J.setZero();
            pinocchio::getFrameJacobian(model, data, fid, pinocchio::LOCAL_WORLD_ALIGNED, J);
            tau.noalias() += J.topRows<3>().transpose() * f;
            fsum += f;
        }
        tau.noalias() -= data.Jcom.transpose() * fsum;
        double dt = bench_now_ns() - t0;
        sink = sink + tau[6];
        return dt;
    };
    for (int i = 0; i < kWarm + kRun; ++i) {
        double dt = pin_jtf(i);
        if (i >= kWarm) {
            g_t[i - kWarm] = dt;
        }
    }
    double pin_p99, pin_med = med_p99(g_t, &pin_p99);

    // --- Pinocchio: generalized gravity (RNEA) ----------------------------------------------
    for (int i = 0; i < kWarm + kRun; ++i) {
        bench_posture(fw, i);
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            q[qidx[j]] = fw[j];
        }
        double t0 = bench_now_ns();
        const Eigen::VectorXd &g = pinocchio::computeGeneralizedGravity(model, data, q);
        double dt = bench_now_ns() - t0;
        sink = sink + g[7];
        if (i >= kWarm) {
            g_t[i - kWarm] = dt;
        }
    }
    double rnea_p99, rnea_med = med_p99(g_t, &rnea_p99);

    // --- firmware: the whole wbc_step and its J_S^T f product alone ---------------------------
    static wbc_t w;
    wbc_config_t cfg;
    wbc_input_t in;
    wbc_output_t out;
    bench_setup(&w, &cfg, &in, 0);
    int wi = 0;
    auto wbc_one = [&]() {
        bench_tick(&in, wi++);
        double t0 = bench_now_ns();
        wbc_step(&w, &in, &out);
        double dt = bench_now_ns() - t0;
        sink = sink + out.tau_Nm[3];
        return dt;
    };
    for (int i = 0; i < kWarm + kRun; ++i) {
        double dt = wbc_one();
        if (i >= kWarm) {
            g_t[i - kWarm] = dt;
        }
    }
    double wbc_p99, wbc_med = med_p99(g_t, &wbc_p99);
    static wbc_kin_t k;
    int link[CB_N_CONTACTS];
    double pb[CB_N_CONTACTS][3], fs[CB_N_CONTACTS][3], R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double tk[WBC_NDOF];
    for (int i = 0; i < kWarm + kRun; ++i) {
        bench_posture(fw, i);
        double t0 = bench_now_ns();
        wbc_kin_fk(&k, fw);
        for (int c = 0; c < CB_N_CONTACTS; ++c) {
            link[c] = cb_contacts[c].link;
            wbc_kin_point_b(&k, link[c], cb_contacts[c].pos_m, pb[c]);
            fs[c][0] = fs[c][1] = 0;
            fs[c][2] = f[2];
        }
        wbc_kin_jtf(&k, R, CB_N_CONTACTS, link, pb, fs, 1, 0, tk);
        double dt = bench_now_ns() - t0;
        sink = sink + tk[5];
        if (i >= kWarm) {
            g_t[i - kWarm] = dt;
        }
    }
    double jtf_p99, jtf_med = med_p99(g_t, &jtf_p99);

    std::printf("bench_wbc_pinocchio: CB URDF, nv = %d, 8 sole corners, %d runs each\n",
                static_cast<int>(model.nv), kRun);
    std::printf("  Pinocchio J_S^T f (frame + CoM Jacobians)   median %6.2f us  p99 %6.2f us\n",
                pin_med * 1e-3, pin_p99 * 1e-3);
    std::printf("  Pinocchio generalized gravity (RNEA)        median %6.2f us  p99 %6.2f us\n",
                rnea_med * 1e-3, rnea_p99 * 1e-3);
    std::printf("  firmware FK + O(n) J_S^T f (same product)   median %6.2f us  p99 %6.2f us\n",
                jtf_med * 1e-3, jtf_p99 * 1e-3);
    std::printf("  firmware whole wbc_step (2 hand tasks)      median %6.2f us  p99 %6.2f us\n",
                wbc_med * 1e-3, wbc_p99 * 1e-3);
    std::printf(
        "  ratio Pinocchio J^T f / whole wbc_step      %.2fx (target > 1, wbc_step <= 5 us: %s)\n",
        pin_med / wbc_med, (pin_med > wbc_med && wbc_med <= 5000.0) ? "met" : "NOT met");
    std::printf("  ratio Pinocchio J^T f / firmware J^T f      %.2fx\n", pin_med / jtf_med);

    // --- pairwise: Pinocchio J^T f block, wbc_step block, alternating ---------------------
    std::vector<double> ratio(kPairs), ba(kBlock), bb(kBlock);
    int pi = kWarm + kRun;
    for (int p = 0; p < kPairs; ++p) {
        for (int k = 0; k < kBlock; ++k) {
            ba[k] = pin_jtf(pi++);
        }
        for (int k = 0; k < kBlock; ++k) {
            bb[k] = wbc_one();
        }
        double dummy, ma = med_p99(ba, &dummy), mb = med_p99(bb, &dummy);
        ratio[p] = ma / mb;
    }
    std::sort(ratio.begin(), ratio.end());
    const double r25 = ratio[kPairs / 4], r50 = ratio[kPairs / 2], r75 = ratio[3 * kPairs / 4];
    std::printf("  pairwise (%d pairs of %d-call blocks, A B A B ...): Pinocchio J^T f / whole "
                "wbc_step median %.2fx (quartiles %.2f-%.2f, min %.2f, max %.2f; goal >= 2x: %s)\n",
                kPairs, kBlock, r50, r25, r75, ratio.front(), ratio.back(),
                r50 >= 2.0 ? "met" : "NOT met");
    (void)sink;
    return 0;
}
