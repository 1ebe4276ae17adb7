/* Internal ODE helpers shared by the CB world and the physics-sanity tests. */
#include "cbsim_phys.h"

static int g_ode_refs;

void cbsim_phys_ode_acquire(void)
{
    if (g_ode_refs++ == 0) {
        dInitODE2(0);
        dAllocateODEDataForThread(dAllocateMaskAll);
    }
}

void cbsim_phys_ode_release(void)
{
    if (g_ode_refs > 0 && --g_ode_refs == 0) {
        dCloseODE();
    }
}

void cbsim_soft_erp_cfm(double k, double c, double h_s, double *erp, double *cfm)
{
    /* ODE manual, "Soft constraint and constraint force mixing": a constraint with
     * ERP = h k / (h k + c) and CFM = 1 / (h k + c) behaves like a spring k with damper c. */
    double d = h_s * k + c;
    *erp = h_s * k / d;
    *cfm = 1.0 / d;
}

void cbsim_phys_world_setup(dWorldID w, const cbsim_stepper_cfg_t *s)
{
    dWorldSetGravity(w, 0.0, 0.0, -CB_GRAVITY_M_S2);
    dWorldSetERP(w, s->global_erp);
    dWorldSetCFM(w, s->global_cfm);
    dWorldSetQuickStepNumIterations(w, s->iterations);
    dWorldSetQuickStepW(w, s->sor_w);
    dWorldSetAutoDisableFlag(w, 0);
    dWorldSetContactSurfaceLayer(w, 0.0);
}

int cbsim_phys_step(dWorldID w, const cbsim_stepper_cfg_t *s, double h)
{
    int ok = s->kind == CBSIM_STEPPER_DIRECT ? dWorldStep(w, h) : dWorldQuickStep(w, h);
    return ok ? 0 : -1;
}

void cbsim_phys_surface(dSurfaceParameters *surf, const cbsim_contact_cfg_t *c, double h)
{
    double erp, cfm;
    cbsim_soft_erp_cfm(c->stiffness_N_m, c->damping_N_s_m, h, &erp, &cfm);
    *surf = (dSurfaceParameters){0};
    /* dContactApprox1: friction pyramid scaled by the normal force (Coulomb-like, mu). */
    surf->mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM;
    surf->mu = c->mu;
    surf->soft_erp = erp;
    surf->soft_cfm = cfm;
}

int cbsim_phys_collide(dWorldID w, dJointGroupID group, dGeomID g, dBodyID b, dGeomID ground,
                       const dSurfaceParameters *surf, int max, dContact *out, dJointFeedback *fb)
{
    if (max <= 0) {
        return 0;
    }
    int n = dCollide(g, ground, max, &out[0].geom, (int)sizeof(dContact));
    for (int i = 0; i < n; ++i) {
        out[i].surface = *surf;
        dJointID j = dJointCreateContact(w, group, &out[i]);
        dJointAttach(j, b, 0);
        dJointSetFeedback(j, &fb[i]);
    }
    return n;
}
