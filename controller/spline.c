/* Samples of periodic uniform cubic B-splines (controller/spline.py: spline_samples).

   pieces: knots x rows x 4, C order: on knot interval i (t in [i h, (i + 1) h), h =
   period / knots), the coefficients of 1, s, s^2, s^3 (s = t / h - i) of each row.
   out: for each of the count times, the rows' values, then first and then second time
   derivatives (3 rows doubles per time), each value plus rate * t and each first
   derivative plus rate. */

#include <math.h>

void biogait_spline_samples(const double *pieces, long long knots, long long rows, double period,
                            const double *rates, const double *times, long long count,
                            double *out)
{
    const double h = period / (double)knots;
    for (long long k = 0; k < count; ++k) {
        const double t = times[k];
        double within = fmod(t, period);
        if (within < 0)
            within += period;
        const double u = within / h;
        long long i = (long long)floor(u);
        if (i > knots - 1)
            i = knots - 1;
        const double s = u - (double)i;
        const double *a = pieces + i * rows * 4;
        double *value = out + k * 3 * rows, *first = value + rows, *second = first + rows;
        for (long long r = 0; r < rows; ++r, a += 4) {
            value[r] = ((a[3] * s + a[2]) * s + a[1]) * s + a[0] + rates[r] * t;
            first[r] = ((3 * a[3] * s + 2 * a[2]) * s + a[1]) / h + rates[r];
            second[r] = (6 * a[3] * s + 2 * a[2]) / (h * h);
        }
    }
}
