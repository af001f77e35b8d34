/*
 * hover.c: MPC, NDI and ANDI through libquadrs, each flying its own plant (the
 * library's model, 20 RK4 steps of 1 ms per 20 ms period) from the origin to the hover
 * point (1, -1, 2) m against a constant wind (0.5, -0.3, 0) N; a wind UKF alone is fed
 * ANDI's plant state and applied thrusts. Also shows the error handling: a bad
 * setting is refused with its code and a message naming it, and *out stays NULL.
 *
 *   ./hover [steps]      (default 250 = 5 s)
 *
 * stdout: "<controller> <k> <code> <u1..u4 as IEEE-754 hex bits>" per step (for the
 * UKF: its wind estimate), compared byte for byte with the Rust loop
 * (crates/quad-ffi/examples/reference_log.rs hover) by scripts/test_ffi.sh.
 */
#include "quadrs.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DT 0.02
#define PLANT_DT 0.001
#define SUBSTEPS 20

static void log_bits(const char *name, long k, int code, const double *v, int n) {
    printf("%s %ld %d", name, k, code);
    for (int i = 0; i < n; i++) {
        uint64_t bits;
        memcpy(&bits, &v[i], sizeof bits);
        printf(" %016" PRIx64, bits);
    }
    printf("\n");
}

static const double WIND[3] = {0.5, -0.3, 0.0};
static const double TARGET[3] = {1.0, -1.0, 2.0};

/* One control period of the plant with u held. */
static int plant(const QuadrsParams *p, double x[QUADRS_NX], const double u[QUADRS_NU]) {
    for (int i = 0; i < SUBSTEPS; i++) {
        int rc = quadrs_rk4_step(p, x, u, WIND, PLANT_DT, x);
        if (rc != QUADRS_CODE_OK) {
            fprintf(stderr, "plant: %s (%s)\n", quadrs_strerror(rc), quadrs_last_error());
            return rc;
        }
    }
    return QUADRS_CODE_OK;
}

static int fail(const char *what, int rc) {
    fprintf(stderr, "%s: %s (%s)\n", what, quadrs_strerror(rc), quadrs_last_error());
    return 1;
}

/* A bad setting is refused, named, and leaves *out NULL. */
static int show_error_handling(const QuadrsParams *p) {
    QuadrsMpcSettings s;
    quadrs_mpc_settings_default(&s);
    s.horizon = 0;
    QuadrsMpc *m = (QuadrsMpc *)&s; /* any non-NULL value: must come back NULL */
    int rc = quadrs_mpc_new(p, &s, &m);
    if (rc != QUADRS_CODE_ERR_SETTINGS || m != NULL || strstr(quadrs_last_error(), "horizon") == NULL) {
        fprintf(stderr, "bad horizon not refused as documented (rc %d)\n", rc);
        return 1;
    }
    fprintf(stderr, "hover.c: horizon 0 refused as expected: %s: %s\n", quadrs_strerror(rc),
            quadrs_last_error());
    return 0;
}

int main(int argc, char **argv) {
    long steps = argc > 1 ? strtol(argv[1], NULL, 10) : 250;
    if (steps <= 0) {
        fprintf(stderr, "usage: hover [steps > 0]\n");
        return 2;
    }
    QuadrsParams p;
    quadrs_params_default(&p);
    if (show_error_handling(&p) != 0) {
        return 1;
    }
    int rc;

    /* MPC */
    QuadrsMpcSettings ms;
    quadrs_mpc_settings_default(&ms);
    QuadrsMpc *mpc = NULL;
    if ((rc = quadrs_mpc_new(&p, &ms, &mpc)) != QUADRS_CODE_OK) return fail("quadrs_mpc_new", rc);
    if ((rc = quadrs_mpc_set_hover(mpc, TARGET)) != QUADRS_CODE_OK) return fail("set_hover", rc);
    double x[QUADRS_NX] = {0};
    double u[QUADRS_NU];
    for (long k = 0; k < steps; k++) {
        rc = quadrs_mpc_step(mpc, (double)k * DT, x, u);
        if (rc < 0) return fail("quadrs_mpc_step", rc);
        log_bits("mpc", k, rc, u, 4);
        if (plant(&p, x, u) != QUADRS_CODE_OK) return 1;
    }
    fprintf(stderr, "hover.c: MPC at (%.3f, %.3f, %.3f) m\n", x[0], x[1], x[2]);
    quadrs_mpc_free(mpc);

    /* NDI */
    QuadrsNdiSettings ns;
    quadrs_ndi_settings_default(&ns);
    QuadrsNdi *ndi = NULL;
    if ((rc = quadrs_ndi_new(&p, &ns, &ndi)) != QUADRS_CODE_OK) return fail("quadrs_ndi_new", rc);
    if ((rc = quadrs_ndi_set_hover(ndi, TARGET)) != QUADRS_CODE_OK) return fail("set_hover", rc);
    memset(x, 0, sizeof x);
    for (long k = 0; k < steps; k++) {
        rc = quadrs_ndi_step(ndi, (double)k * DT, x, u);
        if (rc < 0) return fail("quadrs_ndi_step", rc);
        log_bits("ndi", k, rc, u, 4);
        if (plant(&p, x, u) != QUADRS_CODE_OK) return 1;
    }
    fprintf(stderr, "hover.c: NDI at (%.3f, %.3f, %.3f) m\n", x[0], x[1], x[2]);
    quadrs_ndi_free(ndi);

    /* ANDI, and the wind UKF alone on the same flight */
    QuadrsUkfSettings us;
    quadrs_andi_settings_default(&ns, &us); /* ANDI's law and its 18-state wind filter */
    QuadrsAndi *andi = NULL;
    QuadrsUkf *ukf = NULL;
    if ((rc = quadrs_andi_new(&p, &ns, &us, &andi)) != QUADRS_CODE_OK) return fail("quadrs_andi_new", rc);
    quadrs_ukf_settings_default(&us); /* the standalone filter: the report's 15 states */
    if ((rc = quadrs_andi_set_hover(andi, TARGET)) != QUADRS_CODE_OK) return fail("set_hover", rc);
    if ((rc = quadrs_ukf_new(&p, &us, &ukf)) != QUADRS_CODE_OK) return fail("quadrs_ukf_new", rc);
    memset(x, 0, sizeof x);
    double applied[QUADRS_NU];
    if ((rc = quadrs_hover_input(&p, applied)) != QUADRS_CODE_OK) return fail("hover_input", rc);
    double x_est[QUADRS_NX], wind_est[3];
    for (long k = 0; k < steps; k++) {
        /* a perfect sensor: the measurement is the plant state */
        rc = quadrs_andi_step(andi, (double)k * DT, x, applied, u);
        if (rc < 0) return fail("quadrs_andi_step", rc);
        log_bits("andi", k, rc, u, 4);
        if (k > 0 && (rc = quadrs_ukf_predict(ukf, applied)) != QUADRS_CODE_OK) return fail("ukf_predict", rc);
        if ((rc = quadrs_ukf_update(ukf, x)) != QUADRS_CODE_OK) return fail("ukf_update", rc);
        if ((rc = quadrs_ukf_state(ukf, x_est, wind_est)) != QUADRS_CODE_OK) return fail("ukf_state", rc);
        log_bits("ukf", k, rc, wind_est, 3);
        if (plant(&p, x, u) != QUADRS_CODE_OK) return 1;
        memcpy(applied, u, sizeof applied);
    }
    if ((rc = quadrs_andi_state(andi, x_est, wind_est)) != QUADRS_CODE_OK) return fail("andi_state", rc);
    fprintf(stderr, "hover.c: ANDI at (%.3f, %.3f, %.3f) m, wind estimate (%.3f, %.3f, %.3f) N\n",
            x[0], x[1], x[2], wind_est[0], wind_est[1], wind_est[2]);
    quadrs_andi_free(andi);
    quadrs_ukf_free(ukf);
    return 0;
}
