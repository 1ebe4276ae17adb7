/**
 * @file wbc_kin.h
 * @brief Kinematics of the CB tree for the whole-body controller (procedure P1, §II-D):
 *        forward kinematics in the base frame, CoM, point and CoM-relative Jacobians
 *        J = d(r_point - r_C)/dnu (§II-A, J_P; §II-C, J_S; §III-B, J_F), the O(n) product
 *        J^T f without forming J, and the joint-space inertia (for (8)-(9)).
 *
 * Generalised velocity nu = [omega_w (3), dq (CB_N_JOINTS)]: the base attitude is part of q
 * (§II-D note 1) and its velocity coordinate is the base angular velocity in the world frame.
 * Base translation drops out of every CoM-relative quantity (paper (3): r_C replaces it).
 *
 * All functions are pure: no I/O, no heap, caller-owned storage. Frames: `_b` base (pelvis),
 * `_w` world. Rotation matrices are row-major double[9], R_wb maps base vectors to world.
 */
#ifndef WBC_KIN_H
#define WBC_KIN_H

#include <stdint.h>

#include "cb_config.h"
#include "math/cb_math3.h"

/** Number of generalised velocity coordinates: base angular velocity (3) + joints. */
#define WBC_NDOF (3 + CB_N_JOINTS)

/** Forward kinematics and mass distribution of one posture, all in the base frame. */
typedef struct {
    double R_b[CB_N_LINKS][9];    /**< link orientation in the base frame */
    double o_b_m[CB_N_LINKS][3];  /**< link frame origin (= its parent joint's origin) */
    double a_b[CB_N_JOINTS][3];   /**< joint axis, unit, base frame */
    double c_b_m[CB_N_LINKS][3];  /**< link CoM */
    double msub_kg[CB_N_LINKS];   /**< mass of the subtree rooted at link l */
    double ssub_b[CB_N_LINKS][3]; /**< sum of m * c over that subtree (kg m) */
    double com_b_m[3];            /**< whole-body CoM */
    /* velocities (wbc_kin_vel), base origin taken as fixed */
    double w_b_rad_s[CB_N_LINKS][3]; /**< link angular velocity (base-frame coordinates) */
    double v_b_m_s[CB_N_LINKS][3];   /**< link origin velocity (base-frame coordinates) */
} wbc_kin_t;

/** Forward kinematics (P1) for joint angles q_rad (firmware order). */
void wbc_kin_fk(wbc_kin_t *k, const double q_rad[CB_N_JOINTS]);

/** Link velocities for base angular velocity w_base_b (base frame) and joint rates. */
void wbc_kin_vel(wbc_kin_t *k, const double w_base_b_rad_s[3], const double dq_rad_s[CB_N_JOINTS]);

/** Position (base frame) of point p_local_m fixed in link `link`. (An inline definition,
 *  below, so the caller keeps the result in registers; wbc_kin.c has the external one.) */
inline void wbc_kin_point_b(const wbc_kin_t *k, int link, const double p_local_m[3],
                            double p_b_m[3]);

/** Velocity (base-frame coordinates, base origin fixed) of a point given in the base frame
 *  and fixed in `link`. Needs wbc_kin_vel first. (Inline definition below, as above.) */
inline void wbc_kin_point_vel_b(const wbc_kin_t *k, int link, const double p_b_m[3],
                                double v_b_m_s[3]);

/** CoM velocity (base-frame coordinates, base origin fixed). Needs wbc_kin_vel first. */
void wbc_kin_com_vel_b(const wbc_kin_t *k, double v_b_m_s[3]);

/** 1 if joint j moves link `link` (j is on the path from the base to the link). */
int wbc_kin_is_ancestor(int joint, int link);

/**
 * Explicit Jacobian (3 x WBC_NDOF, row-major) of a point fixed in `link`, world frame.
 * com_relative = 1: d(r - r_C)/dnu (paper J_P / J_S / J_F); 0: d(r - r_base)/dnu.
 */
void wbc_kin_jacobian(const wbc_kin_t *k, const double R_wb[9], int link, const double p_local_m[3],
                      int com_relative, double J[3 * WBC_NDOF]);

/** CoM Jacobian d(r_C - r_base)/dnu, world frame, 3 x WBC_NDOF row-major. */
void wbc_kin_com_jacobian(const wbc_kin_t *k, const double R_wb[9], double J[3 * WBC_NDOF]);

/**
 * Fast path tau = sum_i J_i^T f_i in O(links + points) (no Jacobian is formed).
 * Points: n points, each fixed in link[i] at p_b_m[i] (base frame), force f_w_N[i] (world).
 * com_relative selects J as in wbc_kin_jacobian. tau_out[WBC_NDOF]: rows 0..2 are the base
 * attitude rows (world frame, a moment in N m), rows 3.. the joint torques. Adds to tau_out
 * if accumulate != 0, else overwrites.
 */
void wbc_kin_jtf(const wbc_kin_t *k, const double R_wb[9], int n, const int link[],
                 const double p_b_m[][3], const double f_w_N[][3], int com_relative, int accumulate,
                 double tau_out[WBC_NDOF]);

/**
 * tau = sum_i J_wi^T m_i for pure moments m_w_Nm[i] (world) on links link[i]: the angular
 * Jacobian of a link (its angular velocity = omega_w + sum of the axes of the joints on its
 * path times their rates), transposed. Rows 0..2 (base attitude, world) get sum m_i, joint j
 * gets a_j . m_i (base frame) for every link it moves. A pure moment has no net force, so the
 * CoM-relative and base-relative Jacobians give the same product. O(n depth). Adds to tau_out
 * if accumulate != 0, else overwrites (as wbc_kin_jtf).
 */
void wbc_kin_jtm(const wbc_kin_t *k, const double R_wb[9], int n, const int link[],
                 const double m_w_Nm[][3], int accumulate, double tau_out[WBC_NDOF]);

/** Adds -(gravity torque of each joint's subtree) to tau_out (G-comp with the base fixed,
 *  = com-relative J^T (M g) restricted to the joints). g_w is gravity in the world frame. */
void wbc_kin_gravity_comp(const wbc_kin_t *k, const double R_wb[9], const double g_w_m_s2[3],
                          double tau_out[WBC_NDOF]);

/** Scratch of wbc_kin_inertia (doubles): composite inertias and the CoM Jacobian. */
#define WBC_KIN_INERTIA_WORK (CB_N_LINKS * 9 + 3 * WBC_NDOF)

/**
 * Joint-space inertia over nu with the base origin fixed (H, WBC_NDOF^2 row-major), or, with
 * com_locked = 1, the CoM-decoupled inertia I(q) = H - m Jc^T Jc of paper (3). Composite
 * rigid bodies (Featherstone's CRBA): H_ed = S_d^T Ic_e S_e for d an ancestor of e, so each
 * entry that is not zero by the tree structure costs O(1) and the fill O(n depth); the CoM
 * term of I(q) is dense (O(n^2)). `work` is caller-owned scratch of WBC_KIN_INERTIA_WORK
 * doubles (not aliasing H): nothing large on the stack (the bare-metal WBC image's 8 KB stack
 * budget, docs/mcu.md).
 */
void wbc_kin_inertia(const wbc_kin_t *k, const double R_wb[9], int com_locked,
                     double H[WBC_NDOF * WBC_NDOF], double work[WBC_KIN_INERTIA_WORK]);

/**
 * Weighted sum of point Jacobians, base frame, transposed: JT[d] is column d of
 * sum_i w_i J_i, J_i = d(p_i - r_C)/dnu_b (com_relative) or d(p_i - r_base)/dnu_b, where nu_b
 * = [omega_b (base frame), dq]. Points as in wbc_kin_jtf (link[i], p_b_m[i] base frame). O(n
 * + links): no Jacobian is formed per point. (The world-frame Jacobian of wbc_kin_jacobian is
 * R_wb J_b with the base columns multiplied by R_wb^T.)
 */
void wbc_kin_jacobian_sum_b(const wbc_kin_t *k, int n, const int link[], const double p_b_m[][3],
                            const double w[], int com_relative, double JT[WBC_NDOF][3]);

/** Dofs of the floating-base inertia used by wbc_kin_inv_inertia_3: base translation (3),
 *  base attitude (3), joints. */
#define WBC_KIN_FB_NDOF (6 + CB_N_JOINTS)
/** Scratch of wbc_kin_inv_inertia_3 (doubles): composite inertias, the tree-sparse
 *  floating-base inertia and its factor (stored in a dense WBC_KIN_FB_NDOF^2 array of which
 *  only the entries of ancestor pairs are touched: nothing is zeroed), the joints' motion
 *  vectors and the right-hand sides. */
#define WBC_KIN_INV_INERTIA_WORK                                                                   \
    (CB_N_LINKS * 9 + WBC_KIN_FB_NDOF * WBC_KIN_FB_NDOF + 6 * WBC_KIN_FB_NDOF)

/**
 * G = J I(q)^-1 J^T (3 x 3, row-major, the frame of J's rows) for the CoM-locked inertia I(q)
 * of paper (3) restricted to the base attitude and the joints with joint_active[j] != 0
 * (inactive joints are locked: their rows and columns are dropped, as the (9) of the paper
 * over the P4 joint set; joint_active NULL: all active), and a 3 x WBC_NDOF Jacobian given
 * transposed in base coordinates JT[d] (column d; see wbc_kin_jacobian_sum_b; only active columns
 * are read).
 *
 * O(n depth^2) without forming I(q): I(q) is the Schur complement of the base-translation
 * block of the floating-base inertia (coordinates: base origin velocity, omega_b, dq), so
 * I^-1 is the attitude-and-joint block of its inverse. That matrix is tree-sparse; its
 * composite-rigid-body entries are factored H = L^T L without fill-in (Featherstone,
 * "Efficient factorization of the joint-space inertia matrix for branched kinematic trees",
 * IJRR 2005), then G = Y^T Y with L^T Y = [0; J^T]. Returns 1, or 0 if a pivot is not
 * positive (> 1e-12): I(q) singular. `work`: WBC_KIN_INV_INERTIA_WORK doubles, caller-owned.
 */
int wbc_kin_inv_inertia_3(const wbc_kin_t *k, const uint8_t joint_active[CB_N_JOINTS],
                          const double JT[WBC_NDOF][3], double G[9],
                          double work[WBC_KIN_INV_INERTIA_WORK]);

/* --- small 3-D helpers: firmware/math/cb_math3.h (cb_v3_*, cb_m3_*, cb_quat_to_R) --- */
/* (the two below spell the products out: an inline definition with external linkage may not
 * call the static helpers above, C11 6.7.4) */
inline void wbc_kin_point_b(const wbc_kin_t *k, int link, const double p_local_m[3],
                            double p_b_m[3])
{
    const double *R = k->R_b[link], *o = k->o_b_m[link], *v = p_local_m;
    const double x = R[0] * v[0] + R[1] * v[1] + R[2] * v[2];
    const double y = R[3] * v[0] + R[4] * v[1] + R[5] * v[2];
    const double z = R[6] * v[0] + R[7] * v[1] + R[8] * v[2];
    p_b_m[0] = o[0] + x;
    p_b_m[1] = o[1] + y;
    p_b_m[2] = o[2] + z;
}

inline void wbc_kin_point_vel_b(const wbc_kin_t *k, int link, const double p_b_m[3],
                                double v_b_m_s[3])
{
    const double *o = k->o_b_m[link], *w = k->w_b_rad_s[link], *v = k->v_b_m_s[link];
    const double d0 = p_b_m[0] - o[0], d1 = p_b_m[1] - o[1], d2 = p_b_m[2] - o[2];
    const double x = w[1] * d2 - w[2] * d1, y = w[2] * d0 - w[0] * d2, z = w[0] * d1 - w[1] * d0;
    v_b_m_s[0] = v[0] + x;
    v_b_m_s[1] = v[1] + y;
    v_b_m_s[2] = v[2] + z;
}

#endif /* WBC_KIN_H */
