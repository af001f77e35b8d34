//! Observability of the augmented (state + wind) model at hover, checked against an
//! independent, analytic argument.

use nalgebra::{DMatrix, DVector, Vector3};
use quad_ctrl::estimation::{
    augmented_hover_jacobian, observability_matrix, observability_rank,
    observability_singular_values, output_matrix, unobservable_directions, MeasurementSet,
    IDX_WIND, NZ,
};
use quad_dyn::{jacobians_fd, Params, Quadrotor, State};

fn model() -> Quadrotor {
    Quadrotor::new(Params::default()).unwrap()
}

/// The augmented Jacobian built independently: finite differences of
/// `Quadrotor::derivative` in the state and in the external force.
fn jacobian_fd(model: &Quadrotor) -> DMatrix<f64> {
    let x = State::zeros();
    let u = model.hover_input();
    let f0 = Vector3::zeros();
    let (a, _) = jacobians_fd(model, &x, &u, &f0, 1e-6);
    let mut az = DMatrix::zeros(NZ, NZ);
    az.view_mut((0, 0), (12, 12)).copy_from(&a);
    for j in 0..3 {
        let h = 1e-3;
        let mut fp = f0;
        let mut fm = f0;
        fp[j] += h;
        fm[j] -= h;
        let d = (model.derivative(&x, &u, &fp) - model.derivative(&x, &u, &fm)) / (2.0 * h);
        az.view_mut((0, IDX_WIND + j), (12, 1)).copy_from(&d);
    }
    az
}

#[test]
fn augmented_jacobian_matches_finite_differences() {
    let m = model();
    let a = augmented_hover_jacobian(&m);
    let a = DMatrix::from_column_slice(NZ, NZ, a.as_slice());
    let fd = jacobian_fd(&m);
    assert!((&a - &fd).amax() < 1e-6, "{}", (&a - &fd).amax());
}

#[test]
fn ranks_full_15_report_9() {
    let m = model();
    assert_eq!(observability_rank(&m, MeasurementSet::Full), 15);
    assert_eq!(observability_rank(&m, MeasurementSet::Report), 9);
    // the tolerance sits in a wide gap
    let s = observability_singular_values(&m, MeasurementSet::Report);
    assert!(s[8] > 1e-4 * s[0], "{s:?}");
    assert!(s[9] < 1e-12 * s[0], "{s:?}");
    let s = observability_singular_values(&m, MeasurementSet::Full);
    assert!(s[14] > 1e-4 * s[0], "{s:?}");
    assert_eq!(unobservable_directions(&m, MeasurementSet::Full).ncols(), 0);
}

/// The report's set: position (3), yaw (1) and the two tilt/wind combinations
/// (d theta, d F_x) = (1, -m g), (d phi, d F_y) = (1, m g) span an A-invariant
/// subspace inside ker C, hence are unobservable: nullity >= 6, so rank <= 9.
#[test]
fn report_set_unobservable_directions_are_the_analytic_ones() {
    let m = model();
    let p = m.params();
    let mg = p.mass * p.g;
    let mut v = DMatrix::zeros(NZ, 6);
    v[(0, 0)] = 1.0;
    v[(1, 1)] = 1.0;
    v[(2, 2)] = 1.0;
    v[(8, 3)] = 1.0; // yaw
    v[(7, 4)] = 1.0; // theta ...
    v[(IDX_WIND, 4)] = -mg; // ... against F_x
    v[(6, 5)] = 1.0; // phi ...
    v[(IDX_WIND + 1, 5)] = mg; // ... against F_y
    assert_eq!(v.clone().svd(false, false).rank(1e-12), 6);
    let a = jacobian_fd(&m);
    let c = output_matrix(MeasurementSet::Report);
    assert!((&c * &v).amax() < 1e-12, "C V != 0");
    // A V in span(V): least-squares residual vanishes
    let av = &a * &v;
    let coeffs = v.clone().svd(true, true).solve(&av, 1e-12).unwrap();
    let resid = &av - &v * coeffs;
    assert!(
        resid.amax() < 1e-6 * av.amax().max(1.0),
        "A V not in span V: {}",
        resid.amax()
    );
    // and the library's basis spans exactly this subspace
    let q = unobservable_directions(&m, MeasurementSet::Report);
    assert_eq!(q.ncols(), 6);
    for j in 0..6 {
        let col: DVector<f64> = v.column(j).into_owned();
        let proj = &q * (q.transpose() * &col);
        assert!(
            (&col - proj).amax() < 1e-8 * col.amax(),
            "direction {j} not in the basis"
        );
    }
    // each analytic direction is in the null space of the observability matrix
    let o = observability_matrix(&m, MeasurementSet::Report);
    assert!((&o * &v).amax() < 1e-9 * mg);
}

/// The full set: the 12 rows of C = [I 0] plus the velocity rows of C A, whose
/// wind columns are I/m, form a block-triangular 15 x 15 submatrix of the
/// observability matrix with determinant m^-3 != 0, so the rank is 15.
#[test]
fn full_set_is_observable_by_a_block_triangular_minor() {
    let m = model();
    let a = jacobian_fd(&m);
    let c = output_matrix(MeasurementSet::Full);
    let ca = &c * &a;
    let mut minor = DMatrix::zeros(NZ, NZ);
    minor.view_mut((0, 0), (12, NZ)).copy_from(&c);
    minor
        .view_mut((12, 0), (3, NZ))
        .copy_from(&ca.view((3, 0), (3, NZ)));
    let det = minor.determinant();
    let want = m.params().mass.powi(-3);
    assert!((det - want).abs() < 1e-6 * want, "{det} vs {want}");
}
