/* law.c - the constants of the paper's contact law (MODEL.md section 1), derived once.
 * Nothing here computes forces; contact.c does. */
#include <math.h>

#include "dem_core.h"

double dem_law_tcol(double kn, double restitution)
{
    /* gamma = -2 ln(e) / t_col and t_col = pi / sqrt(2 kn / m - gamma^2 / 4) give
     * t_col^2 (2 kn / m) = pi^2 + ln(e)^2. The mass is the small disk's, pi R_S^2. */
    const double m_small = DEM_PI * DEM_R_SMALL * DEM_R_SMALL;
    const double ln_e = log(restitution);
    return sqrt((DEM_PI * DEM_PI + ln_e * ln_e) * m_small / (2.0 * kn));
}

void dem_law_paper(struct dem_law *law, double mu)
{
    const double e = 0.5;
    const double tcol = dem_law_tcol(1.0, e);
    law->kn = 1.0;
    law->kt = 2.0 / 7.0;
    law->gamma_n = -2.0 * log(e) / tcol;
    law->gamma_t = law->gamma_n; /* the paper's one gamma, LAMMPS dampflag = 1 */
    law->mu = mu;
    law->dt = DEM_DT_FRACTION * tcol;
}

int dem_law_check(const struct dem_law *law)
{
    const double v[] = {law->kn, law->kt, law->gamma_n, law->gamma_t, law->mu, law->dt};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        if (!isfinite(v[i]) || v[i] < 0.0)
            return DEM_EINVAL;
    if (law->kn <= 0.0 || law->dt <= 0.0)
        return DEM_EINVAL;
    /* the Coulomb rescaling divides by kt when gamma_t > 0 */
    if (law->gamma_t > 0.0 && law->kt <= 0.0)
        return DEM_EINVAL;
    return DEM_OK;
}
