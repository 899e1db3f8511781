/* contact.c - the contact law of MODEL.md section 2: linear spring-dashpot normal force and a
 * Cundall-Strack tangential spring capped by Coulomb friction, computed operation for
 * operation as LAMMPS pair gran/hooke/history does with its z components zero, so that both
 * round alike. It does not find pairs (neigh.c) or move particles (integrate.c).
 *
 * The loop is the hot path of every run: one pass over the half list, forces on i kept in
 * registers for the row and added once, forces on j scattered. The accumulation order is
 * fixed by the list order (ascending i, then ascending j), see neigh.c.
 */
#include <math.h>
#include <string.h>

#include "dem.h"

void dem_contact_forces(struct dem_system *s, int update_history)
{
    const size_t n = s->n;
    const struct dem_law law = s->law;
    const double kn = law.kn, kt = law.kt, gamman = law.gamma_n, gammat = law.gamma_t;
    const double xmu = law.mu, dt = law.dt;
    const struct dem_box box = s->box;
    const double *restrict x = s->x, *restrict y = s->y;
    const double *restrict vx = s->vx, *restrict vy = s->vy, *restrict w = s->w;
    const double *restrict rad = s->r, *restrict mass = s->m;
    const uint8_t *restrict driven = s->is_driven;
    double *restrict fx = s->fx, *restrict fy = s->fy, *restrict tq = s->tq;
    const size_t *restrict first = s->nl.first;
    const uint32_t *restrict nj = s->nl.j;
    uint8_t *restrict touch = s->nl.is_touching;
    double *restrict shx = s->nl.sx, *restrict shy = s->nl.sy;
    double vxx = 0.0, vxy = 0.0, vyx = 0.0, vyy = 0.0;
    double dxx = 0.0, dxy = 0.0, dyx = 0.0, dyy = 0.0; /* pairs with a driven partner */

    memset(fx, 0, n * sizeof *fx);
    memset(fy, 0, n * sizeof *fy);
    memset(tq, 0, n * sizeof *tq);

    for (size_t i = 0; i < n; i++) {
        const double xtmp = x[i], ytmp = y[i], radi = rad[i];
        const double vxi = vx[i], vyi = vy[i], wi = w[i], mi = mass[i];
        const int drv_i = driven[i];
        double fxi = fx[i], fyi = fy[i], tqi = tq[i];
        for (size_t k = first[i]; k < first[i + 1]; k++) {
            const uint32_t j = nj[k];
            double delx = xtmp - x[j], dely = ytmp - y[j];
            dem_box_min_image(&box, &delx, &dely);
            const double rsq = delx * delx + dely * dely;
            const double radj = rad[j];
            const double radsum = radi + radj;
            if (rsq >= radsum * radsum) {
                touch[k] = 0;
                shx[k] = 0.0;
                shy[k] = 0.0;
                continue;
            }
            const double r = sqrt(rsq);
            const double rinv = 1.0 / r;
            const double rsqinv = 1.0 / rsq;

            /* relative translational velocity, its normal and tangential parts */
            const double vr1 = vxi - vx[j], vr2 = vyi - vy[j];
            const double vnnr = vr1 * delx + vr2 * dely;
            const double vn1 = delx * vnnr * rsqinv, vn2 = dely * vnnr * rsqinv;
            const double vt1 = vr1 - vn1, vt2 = vr2 - vn2;

            /* relative rotational velocity (z) */
            const double wr3 = (radi * wi + radj * w[j]) * rinv;

            /* effective mass; a driven partner counts as infinitely heavy */
            const double mj = mass[j];
            double meff = mi * mj / (mi + mj);
            const int drv_j = driven[j];
            if (drv_i)
                meff = mj;
            if (drv_j)
                meff = mi;

            /* normal force: Hookean spring + velocity damping, not clamped */
            const double damp = meff * gamman * vnnr * rsqinv;
            const double ccel = kn * (radsum - r) * rinv - damp;

            /* tangential slip velocity at the contact */
            const double vtr1 = vt1 + dely * wr3;
            const double vtr2 = vt2 - delx * wr3;

            /* Cundall-Strack spring: advance, then project onto the tangent line */
            touch[k] = 1;
            double s1 = shx[k], s2 = shy[k];
            if (update_history) {
                s1 += vtr1 * dt;
                s2 += vtr2 * dt;
            }
            /* LAMMPS tests shrmag = |s| != 0; |s|^2 != 0 is the same test without the root */
            const double shrmag2 = s1 * s1 + s2 * s2;
            const double rsht = (s1 * delx + s2 * dely) * rsqinv;
            if (update_history) {
                s1 -= rsht * delx;
                s2 -= rsht * dely;
            }

            /* tangential force = spring + damping, capped at mu |F_n| */
            double fs1 = -(kt * s1 + meff * gammat * vtr1);
            double fs2 = -(kt * s2 + meff * gammat * vtr2);
            /* The Coulomb test |F_t| > fn, as LAMMPS makes it (sqrt, then compare), but the
             * root is only taken when the squares do not already decide: |F_t|^2 below
             * fn^2 (1 - 1e-12) means sqrt(|F_t|^2) < fn after correct rounding. */
            const double fs2sq = fs1 * fs1 + fs2 * fs2;
            const double fn = xmu * fabs(ccel * r);
            const int surely_below = fn > 1e-150 && fs2sq < fn * fn * (1.0 - 1e-12);
            const double fs = surely_below ? 0.0 : sqrt(fs2sq);
            if (!surely_below && fs > fn) {
                if (shrmag2 != 0.0) {
                    const double ratio = fn / fs;
                    s1 = ratio * (s1 + meff * gammat * vtr1 / kt) - meff * gammat * vtr1 / kt;
                    s2 = ratio * (s2 + meff * gammat * vtr2 / kt) - meff * gammat * vtr2 / kt;
                    fs1 *= ratio;
                    fs2 *= ratio;
                } else {
                    fs1 = 0.0;
                    fs2 = 0.0;
                }
            }
            shx[k] = s1;
            shy[k] = s2;

            /* forces and torques */
            const double f1 = delx * ccel + fs1;
            const double f2 = dely * ccel + fs2;
            fxi += f1;
            fyi += f2;
            const double tor3 = rinv * (delx * fs2 - dely * fs1);
            tqi -= radi * tor3;
            fx[j] -= f1;
            fy[j] -= f2;
            tq[j] -= radj * tor3;

            vxx += f1 * delx;
            vxy += f1 * dely;
            vyx += f2 * delx;
            vyy += f2 * dely;
            if (drv_i | drv_j) {
                dxx += f1 * delx;
                dxy += f1 * dely;
                dyx += f2 * delx;
                dyy += f2 * dely;
            }
        }
        fx[i] = fxi;
        fy[i] = fyi;
        tq[i] = tqi;
    }
    s->virial[0] = vxx;
    s->virial[1] = vxy;
    s->virial[2] = vyx;
    s->virial[3] = vyy;
    s->virial_driven[0] = dxx;
    s->virial_driven[1] = dxy;
    s->virial_driven[2] = dyx;
    s->virial_driven[3] = dyy;

    if (s->gx != 0.0 || s->gy != 0.0)
        for (size_t i = 0; i < n; i++)
            if (!driven[i]) {
                fx[i] += mass[i] * s->gx;
                fy[i] += mass[i] * s->gy;
            }
    if (s->damping > 0.0) {
        const double c = s->damping;
        for (size_t i = 0; i < n; i++)
            if (!driven[i]) {
                fx[i] -= mass[i] * c * vx[i];
                fy[i] -= mass[i] * c * vy[i];
                tq[i] -= 0.5 * mass[i] * rad[i] * rad[i] * c * w[i];
            }
    }
}
