/**
 * @file cbsim_phys.h
 * @brief Internal ODE helpers of cbsim shared with the physics-sanity tests (pendulum, box
 *        drop): the same stepper setup, step call and contact generation as the robot world.
 *        Not part of the firmware-facing API; requires <ode/ode.h>.
 */
#ifndef CBSIM_PHYS_H
#define CBSIM_PHYS_H

#include <ode/ode.h>

#include "cbsim.h"

/** Reference-counted dInitODE2 / dCloseODE (single-threaded use). */
void cbsim_phys_ode_acquire(void);
void cbsim_phys_ode_release(void);

/** Gravity (-z, CB_GRAVITY_M_S2), ERP/CFM, QuickStep iterations and SOR, no auto-disable. */
void cbsim_phys_world_setup(dWorldID w, const cbsim_stepper_cfg_t *s);

/** One step of length h with the configured stepper. Returns 0 on success. */
int cbsim_phys_step(dWorldID w, const cbsim_stepper_cfg_t *s, double h);

/** Fills the contact surface (dContactApprox1 friction, soft ERP/CFM from k, c, h). */
void cbsim_phys_surface(dSurfaceParameters *surf, const cbsim_contact_cfg_t *c, double h);

/**
 * Collides geom `g` (on body `b`) with static geom `ground`, creates contact joints in
 * `group` attached (b, 0) with `surf`, and gives each joint a feedback slot from `fb`.
 * `out` receives the contact geometry. Returns the number of contacts created (<= max).
 */
int cbsim_phys_collide(dWorldID w, dJointGroupID group, dGeomID g, dBodyID b, dGeomID ground,
                       const dSurfaceParameters *surf, int max, dContact *out, dJointFeedback *fb);

/** Access to the ODE objects of an initialised emulator (tests, tools): the world, the body of
 *  link l (its origin is the link CoM), the hinge of joint k (body1 = child). */
dWorldID cbsim_phys_world(const cbsim_t *sim);
dBodyID cbsim_phys_body(const cbsim_t *sim, int link);
dJointID cbsim_phys_joint(const cbsim_t *sim, int joint);

#endif /* CBSIM_PHYS_H */
