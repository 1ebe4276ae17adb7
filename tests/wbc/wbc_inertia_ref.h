/* The O(n^2) joint-space inertia and the dense (9) solve that the firmware used until the
 * composite-rigid-body recursion and the tree-sparse factorization replaced them
 * (firmware/wbc/wbc_kin.c at a81a11d, firmware/wbc/wbc.c inertia_correction), kept verbatim
 * as references for tests/wbc/test_wbc_kin.c: every entry of H built pair by pair, then a
 * dense Cholesky of the reduced I(q). */
#ifndef WBC_INERTIA_REF_H
#define WBC_INERTIA_REF_H

#include <stdint.h>

#include "wbc/wbc_kin.h"

/** The former wbc_kin_inertia (same contract). */
void ref_kin_inertia(const wbc_kin_t *k, const double R_wb[9], int com_locked,
                     double H[WBC_NDOF * WBC_NDOF], double work[WBC_KIN_INERTIA_WORK]);

/**
 * The former core of inertia_correction: J_P = sum_i w_i J_S,i (explicit CoM-relative
 * world-frame Jacobians of points p_local[i] on link[i]), I(q) by ref_kin_inertia reduced to
 * the base attitude and the active joints, G = J_P I^-1 J_P^T (world frame) by a dense
 * Cholesky solve. Returns 0 if I is not positive definite.
 */
int ref_inv_inertia_3(const wbc_kin_t *k, const double R_wb[9], int n, const int link[],
                      const double p_local[][3], const double w[], const uint8_t joint_active[],
                      double G[9]);

#endif
