/*
 * figure8.c: the report's scenario in C through libquadrs. The default MPC tracks its
 * default reference (the report's figure-8) under the report's gust
 * F_x = 5 sin(2 pi t / 50) N; the plant is the library's model, 20 RK4 steps of 1 ms
 * per 20 ms control period.
 *
 *   ./figure8 [steps]      (default 1000 = 20 s)
 *
 * stdout: one line per control step, "mpc <k> <code> <u1> <u2> <u3> <u4>", each thrust
 * as the 16 hex digits of its IEEE-754 bits; scripts/test_ffi.sh compares it with the
 * same loop written in Rust (crates/quad-ffi/examples/reference_log.rs), byte for byte.
 * stderr: the final tracking error and the mean step time.
 */
#include "quadrs.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define DT 0.02
#define PLANT_DT 0.001
#define SUBSTEPS 20
#define PI 3.14159265358979323846 /* the double nearest pi, as Rust's core::f64::consts::PI */

static void log_line(const char *name, long k, int code, const double u[4]) {
    printf("%s %ld %d", name, k, code);
    for (int i = 0; i < 4; i++) {
        uint64_t bits;
        memcpy(&bits, &u[i], sizeof bits);
        printf(" %016" PRIx64, bits);
    }
    printf("\n");
}

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
    long steps = argc > 1 ? strtol(argv[1], NULL, 10) : 1000;
    if (steps <= 0) {
        fprintf(stderr, "usage: figure8 [steps > 0]\n");
        return 2;
    }
    if (quadrs_abi_version() != QUADRS_ABI_VERSION) {
        fprintf(stderr, "libquadrs ABI %u, header %d\n", quadrs_abi_version(), QUADRS_ABI_VERSION);
        return 1;
    }
    QuadrsParams p;
    quadrs_params_default(&p);
    QuadrsMpcSettings s;
    quadrs_mpc_settings_default(&s);
    QuadrsMpc *mpc = NULL;
    int rc = quadrs_mpc_new(&p, &s, &mpc);
    if (rc != QUADRS_CODE_OK) {
        fprintf(stderr, "quadrs_mpc_new: %s (%s)\n", quadrs_strerror(rc), quadrs_last_error());
        return 1;
    }
    double x[QUADRS_NX] = {0};
    double u[QUADRS_NU];
    double step_time = 0.0;
    int status = 0;
    for (long k = 0; k < steps; k++) {
        double t = (double)k * DT;
        double t0 = now_s();
        rc = quadrs_mpc_step(mpc, t, x, u);
        step_time += now_s() - t0;
        if (rc < 0) {
            fprintf(stderr, "step %ld: %s (%s)\n", k, quadrs_strerror(rc), quadrs_last_error());
            status = 1;
            break;
        }
        log_line("mpc", k, rc, u);
        for (int i = 0; i < SUBSTEPS; i++) {
            double ts = t + (double)i * PLANT_DT;
            double wind[3] = {5.0 * sin(2.0 * PI * ts / 50.0), 0.0, 0.0};
            rc = quadrs_rk4_step(&p, x, u, wind, PLANT_DT, x);
            if (rc != QUADRS_CODE_OK) {
                fprintf(stderr, "plant: %s (%s)\n", quadrs_strerror(rc), quadrs_last_error());
                status = 1;
                break;
            }
        }
        if (status != 0) {
            break;
        }
    }
    QuadrsMpcInfo info;
    if (quadrs_mpc_info(mpc, &info) == QUADRS_CODE_OK) {
        double r[QUADRS_SETPOINT_COLUMNS];
        quadrs_reference_figure8((double)steps * DT, r);
        double e = sqrt((x[0] - r[0]) * (x[0] - r[0]) + (x[1] - r[1]) * (x[1] - r[1]) +
                        (x[2] - r[2]) * (x[2] - r[2]));
        fprintf(stderr,
                "figure8.c: %" PRIu64 " steps, %" PRIu64 " fast path, %" PRIu64
                " Clarabel, %" PRIu64 " fallbacks; final position error %.3g m; "
                "mean step %.2f us\n",
                info.steps, info.fast_steps, info.clarabel_steps, info.fallbacks, e,
                1e6 * step_time / (double)steps);
    }
    quadrs_mpc_free(mpc);
    return status;
}
