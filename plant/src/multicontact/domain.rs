//! Contact points, contact sets (domains) and the constrained dynamics of a set with every contact force.
//!
//! A contact point in a set is on the ground without slipping: its velocity is zero, so its
//! acceleration `J xdd + Jdot xd` is zero, and the ground pushes on it with a force `lambda = (t, n)`
//! (tangential along +Y, normal along +Z, on the robot). The dynamics of a set in the floating-base
//! coordinates `x = (y, z, q1..q6)` of [`super::points`] are the KKT system
//! `M_e xdd + h_e = (0, 0, tau' + d + tau_s) + J^T lambda`, `J xdd = -Jdot xd`, solved by the Schur
//! complement `(J M_e^-1 J^T) lambda = -Jdot xd - J M_e^-1 f` (`tau' = tau` with `tau[0] = 0`: the
//! toe is not actuated). The rows of a set: both coordinates of each point, except for a flat foot
//! (both its points in the set), whose rows are toe tangential, toe normal and heel normal: the heel
//! tangential row equals the toe's on a flat foot (rank 3), so the tangential force of a flat foot is
//! only known as a total; it is split between heel and toe in proportion to their normal forces (the
//! same ratio `|t| / n` at both, the friction check of the foot). The knee lock `qd5 = 0` is an extra
//! row when asked for.
//!
//! Domains: every non-empty set is a domain of this rigid model (flight, the empty set, is a fall).
//! Whether a state lies in a set's domain is a property of the state: [`contact_residual`] (its
//! points on the ground and at rest), the normal forces (positive) and `rank_deficient` (independent
//! rows) say it.
//!
//! Double support closes the chain through the other foot. **The other knee is meant locked there**:
//! the kit locks it at the knee strike, before the ground collision, and keeps it locked until the
//! relabelling (the paper's eq. 5), so a double support that begins at the collision begins with it
//! locked; with the stance leg rigid too, double support is a four-bar linkage (one foot on one point)
//! or a rigid triangle (both feet flat) plus the torso. A free knee there would need the knee stop
//! `q5 <= 0` as one more unilateral constraint (the straight knee is where the loop is singular). The
//! knee lock is nevertheless a flag of every function here, and double support with the knee free and
//! bent is tested too.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use super::kkt::solve_kkt;
use super::points::{angles, point_kin_t, NX};
use crate::dynamics::Model;
use crate::impact::floating_mass_matrix;
use crate::kinematics::{abs_angles, Trig};

/// 8x8 floating-base matrix.
pub type Mat8 = SMatrix<f64, NX, NX>;
/// 8-vector in floating-base coordinates.
pub type Vec8 = SVector<f64, NX>;

/// A point of a foot that can touch the ground. `as usize` is its index in [`ContactForces::point`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ContactPoint {
    /// The stance heel (= stance ankle).
    StanceHeel = 0,
    /// The stance toe (the base of the chain).
    StanceToe = 1,
    /// The other (swing) foot's heel (= its ankle).
    OtherHeel = 2,
    /// The other foot's toe.
    OtherToe = 3,
}

impl ContactPoint {
    /// All four, in index order.
    pub const ALL: [ContactPoint; 4] =
        [ContactPoint::StanceHeel, ContactPoint::StanceToe, ContactPoint::OtherHeel, ContactPoint::OtherToe];

    /// `true` for the stance foot's points.
    pub fn on_stance_foot(self) -> bool {
        matches!(self, ContactPoint::StanceHeel | ContactPoint::StanceToe)
    }

    /// `true` for a heel.
    pub fn is_heel(self) -> bool {
        matches!(self, ContactPoint::StanceHeel | ContactPoint::OtherHeel)
    }

    fn bit(self) -> u8 {
        1 << (self as u8)
    }
}

/// Which of the four points touch the ground: bit `k` is [`ContactPoint`] `k`, so the low two bits are
/// the stance foot's code and the high two the other foot's (each 0 air, 1 heel only, 2 toe only,
/// 3 flat), as the FMU outputs `contact[1]`, `contact[2]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct ContactSet(pub u8);

impl ContactSet {
    /// No point in contact (flight).
    pub const EMPTY: ContactSet = ContactSet(0);
    /// Today's flat-foot single support: stance foot flat, other foot in the air.
    pub const STANCE_FLAT: ContactSet = ContactSet(0b0011);
    /// Today's toe phase: stance foot on its toe, other foot in the air.
    pub const STANCE_TOE: ContactSet = ContactSet(0b0010);
    /// Double support with both feet flat.
    pub const BOTH_FLAT: ContactSet = ContactSet(0b1111);

    /// The set of the two foot codes (0 air, 1 heel, 2 toe, 3 flat; values above 3 are masked).
    pub fn from_codes(stance: u8, other: u8) -> Self {
        ContactSet((stance & 3) | ((other & 3) << 2))
    }

    /// The set of the given points.
    pub fn of(points: &[ContactPoint]) -> Self {
        ContactSet(points.iter().fold(0, |b, p| b | p.bit()))
    }

    /// The stance foot's code (0 air, 1 heel only, 2 toe only, 3 flat).
    pub fn stance_code(self) -> u8 {
        self.0 & 3
    }

    /// The other foot's code.
    pub fn other_code(self) -> u8 {
        (self.0 >> 2) & 3
    }

    /// `true` if `cp` is in the set.
    pub fn contains(self, cp: ContactPoint) -> bool {
        self.0 & cp.bit() != 0
    }

    /// The points of the set, in index order.
    pub fn points(self) -> Vec<ContactPoint> {
        ContactPoint::ALL.into_iter().filter(|&p| self.contains(p)).collect()
    }

    /// Number of points in the set.
    pub fn len(self) -> usize {
        (self.0 & 0xf).count_ones() as usize
    }

    /// `true` for the empty set.
    pub fn is_empty(self) -> bool {
        self.0 & 0xf == 0
    }

    /// Union.
    pub fn union(self, other: ContactSet) -> ContactSet {
        ContactSet((self.0 | other.0) & 0xf)
    }

    /// `true` if every point of `self` is in `other`.
    pub fn is_subset(self, other: ContactSet) -> bool {
        self.0 & !other.0 & 0xf == 0
    }

    /// `true` if the set is a domain: every non-empty set is (flight is a fall, not a domain).
    pub fn is_domain(self) -> bool {
        !self.is_empty() && self.0 < 16
    }

    /// `true` if both feet touch the ground.
    pub fn is_double_support(self) -> bool {
        self.stance_code() != 0 && self.other_code() != 0
    }

    /// The fifteen domains, by code.
    pub fn domains() -> Vec<ContactSet> {
        (1..16).map(ContactSet).collect()
    }
}

/// What one constraint row holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Row {
    /// Tangential (Y) velocity of a point.
    Tangential(ContactPoint),
    /// Normal (Z) velocity of a point.
    Normal(ContactPoint),
    /// The knee rate `qd5`.
    Knee,
}

/// The independent constraint rows of a set at a state.
#[derive(Clone, Debug)]
pub struct Rows {
    /// What each row holds.
    pub kind: Vec<Row>,
    /// `J` (rows x 8).
    pub jac: DMatrix<f64>,
    /// `Jdot xd`.
    pub jdot_xd: DVector<f64>,
}

/// The rows of `set` (with the knee lock if `knee_locked`) at `(x, xd)`; see the module documentation
/// for the flat-foot rows.
pub fn constraint_rows(
    model: &Model,
    t: &Trig,
    x: &[f64; NX],
    xd: &[f64; NX],
    set: ContactSet,
    knee_locked: bool,
) -> Rows {
    let p = &model.params;
    let mut kind = Vec::new();
    let mut rows: Vec<[f64; NX]> = Vec::new();
    let mut jd = Vec::new();
    for cp in set.points() {
        let k = point_kin_t(p, t, x, xd, cp);
        let foot_flat = if cp.on_stance_foot() { set.stance_code() == 3 } else { set.other_code() == 3 };
        if !(foot_flat && cp.is_heel()) {
            kind.push(Row::Tangential(cp));
            rows.push(k.jac[0]);
            jd.push(k.jdot_xd[0]);
        }
        kind.push(Row::Normal(cp));
        rows.push(k.jac[1]);
        jd.push(k.jdot_xd[1]);
    }
    if knee_locked {
        kind.push(Row::Knee);
        let mut r = [0.0; NX];
        r[6] = 1.0;
        rows.push(r);
        jd.push(0.0);
    }
    let n = rows.len();
    Rows { kind, jac: DMatrix::from_fn(n, NX, |i, j| rows[i][j]), jdot_xd: DVector::from_vec(jd) }
}

/// Floating-base mass matrix `M_e` and bias `h_e = C_e xd + g_e` (gravity, Coriolis and centrifugal
/// forces; no spring) at `(x, xd)`. The base rows of `h_e` are `-sum_j b_j e(th_j) thd_j^2 - m g`; its
/// angle rows are today's `C(q, qd) qd + g(q)` (the base velocity does not enter them).
pub fn floating_terms(model: &Model, x: &[f64; NX], xd: &[f64; NX]) -> (Mat8, [f64; NX]) {
    let q = angles(x);
    let qd = angles(xd);
    let me = floating_mass_matrix(model, &q);
    let t = Trig::from_q(&q);
    let thd = abs_angles(&qd);
    let c = model.coriolis_matrix(&q, &qd);
    let g = model.gravity_vector(&q);
    let mut h = [0.0; NX];
    for j in 0..6 {
        let w2 = model.b[j] * thd[j] * thd[j];
        h[0] -= w2 * t.c[j];
        h[1] -= w2 * t.s[j];
    }
    h[0] -= model.mtot * model.grav[0];
    h[1] -= model.mtot * model.grav[1];
    for i in 0..6 {
        h[2 + i] = g[i] + (0..6).map(|j| c[i][j] * qd[j]).sum::<f64>();
    }
    (me, h)
}

/// Floating-base energy: kinetic `xd^T M_e xd / 2`, gravity (zero with the stance toe at the origin)
/// and the ankle spring. Equals [`Model::energy`] with the base at rest at the origin.
pub fn floating_energy(model: &Model, x: &[f64; NX], xd: &[f64; NX]) -> f64 {
    let me = floating_mass_matrix(model, &angles(x));
    let v = Vec8::from_column_slice(xd);
    0.5 * (v.transpose() * me * v)[(0, 0)] + model.potential_energy(&angles(x))
        - model.mtot * (model.grav[0] * x[0] + model.grav[1] * x[1])
}

/// Contact forces (or impulses) of a set, on the robot.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ContactForces {
    /// `(tangential, normal)` at each point, indexed by `ContactPoint as usize`; zero if not in contact.
    pub point: [[f64; 2]; 4],
    /// Total `(tangential, normal)` of the stance foot (index 0) and the other foot (index 1).
    pub foot: [[f64; 2]; 2],
    /// Centre of pressure of each foot along its sole, measured from its heel, m: `l n_toe / (n_heel +
    /// n_toe)` (0 for a foot in the air or on its heel, `l` on its toe; NaN for a flat foot without normal
    /// force).
    pub cop: [f64; 2],
    /// The knee-lock multiplier (generalised force on `q5`), 0 if the knee is free.
    pub knee: f64,
}

impl ContactForces {
    /// The forces from the multipliers `lam` of `rows` (feet lengths `l_stance`, `l_other`).
    pub fn from_multipliers(rows: &Rows, lam: &DVector<f64>, set: ContactSet, feet: [f64; 2]) -> Self {
        let mut out = ContactForces::default();
        let mut flat_t = [0.0; 2];
        for (k, r) in rows.kind.iter().enumerate() {
            match *r {
                Row::Tangential(cp) => out.point[cp as usize][0] = lam[k],
                Row::Normal(cp) => out.point[cp as usize][1] = lam[k],
                Row::Knee => out.knee = lam[k],
            }
        }
        for (f, (heel, toe)) in
            [(ContactPoint::StanceHeel, ContactPoint::StanceToe), (ContactPoint::OtherHeel, ContactPoint::OtherToe)]
                .into_iter()
                .enumerate()
        {
            let code = if f == 0 { set.stance_code() } else { set.other_code() };
            let (h, t) = (heel as usize, toe as usize);
            if code == 3 {
                flat_t[f] = out.point[t][0];
                let n = out.point[h][1] + out.point[t][1];
                let (sh, st) = if n != 0.0 { (out.point[h][1] / n, out.point[t][1] / n) } else { (0.5, 0.5) };
                out.point[h][0] = flat_t[f] * sh;
                out.point[t][0] = flat_t[f] * st;
            }
            out.foot[f] = [out.point[h][0] + out.point[t][0], out.point[h][1] + out.point[t][1]];
            out.cop[f] = match code {
                0 | 1 => 0.0,
                2 => feet[f],
                _ => feet[f] * out.point[t][1] / out.foot[f][1],
            };
        }
        out
    }
}

/// The constrained dynamics of a set at one state.
#[derive(Clone, Debug, Default)]
pub struct Dynamics {
    /// Floating-base accelerations `(ydd, zdd, qdd1..qdd6)`.
    pub xdd: [f64; NX],
    /// The angle accelerations (`xdd[2..]`).
    pub qdd: [f64; 6],
    /// Every contact force and the centres of pressure.
    pub forces: ContactForces,
    /// `true` if the constraint rows were found dependent (pseudo-inverse used): a singular pose.
    pub rank_deficient: bool,
}

/// Constrained dynamics of `set` at the floating-base state `(x, xd)` for the joint torques `tau`
/// (`tau[0]` ignored) and the disturbance `d` (both on `q`), the ankle spring included; the knee
/// held if `knee_locked`. `None` if the mass matrix is not positive definite or a value is not finite.
pub fn dynamics(
    model: &Model,
    set: ContactSet,
    x: &[f64; NX],
    xd: &[f64; NX],
    tau: &[f64; 6],
    d: &[f64; 6],
    knee_locked: bool,
) -> Option<Dynamics> {
    let q = angles(x);
    let t = Trig::from_q(&q);
    let (me, h) = floating_terms(model, x, xd);
    let mut f = Vec8::zeros();
    for i in 0..NX {
        f[i] = -h[i];
    }
    for i in 0..6 {
        f[2 + i] += if i == 0 { 0.0 } else { tau[i] } + d[i];
    }
    f[3] += model.spring_torque(&q);
    let rows = constraint_rows(model, &t, x, xd, set, knee_locked);
    let (acc, lam, deficient) = solve_kkt(&me, &rows.jac, &f, &(-&rows.jdot_xd))?;
    let p = &model.params;
    let forces = ContactForces::from_multipliers(&rows, &lam, set, [p.l[0], p.l[5]]);
    let xdd: [f64; NX] = std::array::from_fn(|i| acc[i]);
    Some(Dynamics { xdd, qdd: angles(&xdd), forces, rank_deficient: deficient })
}

/// [`dynamics`] in the paper's minimal coordinates: the stance toe at the origin and at rest (the set
/// should contain the stance toe, else the base accelerates away from rest: see `xdd[..2]`).
pub fn dynamics_q(
    model: &Model,
    set: ContactSet,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau: &[f64; 6],
    d: &[f64; 6],
    knee_locked: bool,
) -> Option<Dynamics> {
    let (x, xd) = super::points::floating(q, qd);
    dynamics(model, set, &x, &xd, tau, d, knee_locked)
}

/// Largest gap of the set's contact points at `(x, xd)`: `(max |z|, max |velocity|)` over its points
/// (tangential positions are not held, they are where the foot stands), and the knee rate if locked.
pub fn contact_residual(
    model: &Model,
    set: ContactSet,
    x: &[f64; NX],
    xd: &[f64; NX],
    knee_locked: bool,
) -> (f64, f64) {
    let t = Trig::from_q(&angles(x));
    let (mut pz, mut v) = (0.0f64, 0.0f64);
    for cp in set.points() {
        let k = point_kin_t(&model.params, &t, x, xd, cp);
        pz = pz.max(k.pos[1].abs());
        v = v.max(k.vel[0].abs()).max(k.vel[1].abs());
    }
    if knee_locked {
        v = v.max(xd[6].abs());
    }
    (pz, v)
}
