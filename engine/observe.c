/* observe.c - observables of the current state: kinetic energy, contacts, the Love-Weber
 * stress and pressure, packing fraction. One implementation, used by every command. */
#include <math.h>
#include <stdlib.h>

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

int dem_rattler_min_contacts(double mu)
{
    return mu > 0.0 ? 2 : 3;
}

int dem_observe_coordination(const struct dem_system *s, int min_contacts,
                             struct dem_coordination *out)
{
    const struct dem_neigh *nl = &s->nl;
    uint32_t *count = calloc(s->n, sizeof *count);
    uint8_t *gone = calloc(s->n, 1);
    if (!count || !gone) {
        free(count);
        free(gone);
        return DEM_ENOMEM;
    }
    size_t n_contacts = 0;
    for (size_t i = 0; i < s->n; i++)
        for (size_t k = nl->first[i]; k < nl->first[i + 1]; k++)
            if (nl->is_touching[k]) {
                count[i]++;
                count[nl->j[k]]++;
                n_contacts++;
            }
    /* remove rattlers until every remaining disk has enough contacts among the remaining */
    size_t kept_contacts = n_contacts, kept = s->n;
    for (int changed = 1; changed;) {
        changed = 0;
        for (size_t i = 0; i < s->n; i++) {
            if (gone[i] || count[i] >= (uint32_t)min_contacts)
                continue;
            gone[i] = 1;
            kept--;
            changed = 1;
            /* drop i's contacts: as row owner and as partner */
            for (size_t k = nl->first[i]; k < nl->first[i + 1]; k++)
                if (nl->is_touching[k] && !gone[nl->j[k]]) {
                    count[nl->j[k]]--;
                    kept_contacts--;
                }
            for (size_t a = 0; a < i; a++) {
                if (gone[a] && a != i)
                    continue;
                for (size_t k = nl->first[a]; k < nl->first[a + 1]; k++)
                    if (nl->j[k] == i && nl->is_touching[k]) {
                        count[a]--;
                        kept_contacts--;
                    }
            }
        }
    }
    out->n_contacts = n_contacts;
    out->n_kept = kept;
    out->n_contacts_kept = kept_contacts;
    out->z = kept ? 2.0 * (double)kept_contacts / (double)kept : 0.0;
    out->rattler_fraction = (double)(s->n - kept) / (double)s->n;
    free(count);
    free(gone);
    return DEM_OK;
}
