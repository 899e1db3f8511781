/* observe.c - observables of the current state: kinetic energy, contacts, the Love-Weber
 * stress and pressure, packing fraction. One implementation, used by every command. */
#include <math.h>

#include "dem.h"

double dem_observe_kinetic(const struct dem_system *s)
{
    double e = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        const double inertia = 0.5 * s->m[i] * s->r[i] * s->r[i];
        e += 0.5 * s->m[i] * (s->vx[i] * s->vx[i] + s->vy[i] * s->vy[i]) +
             0.5 * inertia * s->w[i] * s->w[i];
    }
    return e;
}

size_t dem_observe_n_contacts(const struct dem_system *s)
{
    size_t c = 0;
    for (size_t k = 0; k < s->nl.n_pairs; k++)
        c += s->nl.is_touching[k];
    return c;
}

void dem_observe_stress(const struct dem_system *s, double out[4])
{
    const double area = s->box.lx * s->box.ly;
    double kxx = 0.0, kxy = 0.0, kyy = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        kxx += s->m[i] * s->vx[i] * s->vx[i];
        kxy += s->m[i] * s->vx[i] * s->vy[i];
        kyy += s->m[i] * s->vy[i] * s->vy[i];
    }
    out[0] = (s->virial[0] + kxx) / area;
    out[1] = (s->virial[1] + kxy) / area;
    out[2] = (s->virial[2] + kxy) / area;
    out[3] = (s->virial[3] + kyy) / area;
}

double dem_observe_pressure(const struct dem_system *s)
{
    double sig[4];
    dem_observe_stress(s, sig);
    return 0.5 * (sig[0] + sig[3]);
}

double dem_observe_packing_fraction(const struct dem_system *s)
{
    double a = 0.0;
    for (size_t i = 0; i < s->n; i++)
        a += DEM_PI * s->r[i] * s->r[i];
    return a / (s->box.lx * s->box.ly);
}
