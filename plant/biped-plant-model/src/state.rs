//! The plant FMU's serialised state (`fmi2GetFMUstate` and `fmi2SerializeFMUstate`): one field
//! list per record, the bytes in field order.

use std::cell::OnceCell;

use fmi::serial::{Codec, Reader, SerialError, Writer};
use plant::hybrid::{Biped, Failure, GuardArming, HybridState, Knee, GUARD_COUNT};
use plant::multicontact::ContactSet;
use plant::params::Params;

use super::{CollisionRecord, PlantFmu};

fmi::serial_record! {
    /// The serialised plant FMU (`STATE_VERSION` 3): these fields, in this order, are the bytes.
    #[derive(Clone, Debug, PartialEq)]
    pub(super) struct PlantRecord {
        pub(super) m: [f64; 6],
        pub(super) l: [f64; 6],
        pub(super) c: [f64; 6],
        pub(super) inertia: [f64; 6],
        pub(super) k0: f64,
        pub(super) km: f64,
        pub(super) phi: f64,
        pub(super) g0: f64,
        pub(super) mu: f64,
        pub(super) fall_height: f64,
        pub(super) landing_tol: f64,
        pub(super) tol: f64,
        pub(super) q0: [f64; 6],
        pub(super) qd0: [f64; 6],
        pub(super) contact0: [i32; 2] as Contact0Code,
        pub(super) tau: [f64; 6],
        pub(super) d: [f64; 6],
        /// The running simulation, if initialised.
        pub(super) sim: Option<SimRecord>,
        pub(super) collision: CollisionRecord,
        /// Model Exchange: the guards' arming shifts and whether a mode was entered.
        pub(super) arming: [f64; GUARD_COUNT],
        pub(super) armed: bool,
    }
    check = PlantRecord::check;
}

fmi::serial_record! {
    /// The running simulation: its [`HybridState`] and the integrator's next step size.
    #[derive(Clone, Debug, PartialEq)]
    pub(super) struct SimRecord {
        pub(super) t: f64,
        pub(super) q: [f64; 6],
        pub(super) qd: [f64; 6],
        pub(super) contact: ContactSet as ContactCode,
        pub(super) knee: Knee as KneeCode,
        pub(super) step: u32,
        pub(super) toe_y: f64,
        pub(super) heel_y: f64,
        pub(super) last_event_time: f64,
        pub(super) failure: Option<Failure> as FailureCode,
        pub(super) step_size: f64,
    }
    check = SimRecord::check;
}

impl PlantRecord {
    pub(super) fn of(m: &PlantFmu) -> Self {
        let PlantFmu { params, q0, qd0, contact0, tol, tau, d, sim, collision, derived: _, rhs: _, arming } = m;
        let Params { m, l, c, inertia, k0, km, phi, g0, mu, fall_height, landing_tol } = params.clone();
        let (q0, qd0, contact0, tol, tau, d) = (*q0, *qd0, *contact0, *tol, *tau, *d);
        PlantRecord {
            m,
            l,
            c,
            inertia,
            k0,
            km,
            phi,
            g0,
            mu,
            fall_height,
            landing_tol,
            tol,
            q0,
            qd0,
            contact0,
            tau,
            d,
            sim: sim.as_ref().map(SimRecord::of),
            collision: collision.clone(),
            arming: *arming.shifts(),
            armed: arming.entered(),
        }
    }

    /// The arming shifts are finite and not negative.
    fn check(&self) -> Result<(), SerialError> {
        match GuardArming::from_parts(self.arming, self.armed) {
            Some(_) => Ok(()),
            None => Err(SerialError::Invalid("guard arming shifts".into())),
        }
    }

    pub(super) fn into_model(self) -> PlantFmu {
        let PlantRecord {
            m,
            l,
            c,
            inertia,
            k0,
            km,
            phi,
            g0,
            mu,
            fall_height,
            landing_tol,
            tol,
            q0,
            qd0,
            contact0,
            tau,
            d,
            sim,
            collision,
            arming,
            armed,
        } = self;
        let arming = GuardArming::from_parts(arming, armed).unwrap_or_default();
        let params = Params { m, l, c, inertia, k0, km, phi, g0, mu, fall_height, landing_tol };
        let sim = sim.map(|s| s.restore(params.clone(), tol));
        PlantFmu {
            params,
            q0,
            qd0,
            contact0,
            tol,
            tau,
            d,
            sim,
            collision,
            derived: OnceCell::new(),
            rhs: OnceCell::new(),
            arming,
        }
    }
}

impl SimRecord {
    fn of(sim: &Biped) -> Self {
        let HybridState { t, q, qd, contact, knee, step, toe_y, heel_y, last_event_time, failure } = sim.state.clone();
        SimRecord {
            t,
            q,
            qd,
            contact,
            knee,
            step,
            toe_y,
            heel_y,
            last_event_time,
            failure,
            step_size: sim.step_size_hint(),
        }
    }

    fn restore(self, params: Params, tol: f64) -> Biped {
        let SimRecord { t, q, qd, contact, knee, step, toe_y, heel_y, last_event_time, failure, step_size } = self;
        Biped::restore(
            params,
            tol,
            HybridState { t, q, qd, contact, knee, step, toe_y, heel_y, last_event_time, failure },
            step_size,
        )
    }

    /// The state the integrator continues from is finite.
    fn check(&self) -> Result<(), SerialError> {
        if !self.q.iter().chain(&self.qd).chain([&self.t, &self.toe_y, &self.step_size]).all(|x| x.is_finite()) {
            return Err(SerialError::Invalid("non-finite state value".into()));
        }
        Ok(())
    }
}

/// [`ContactSet`] as its `u8` code (a domain: 1..=15).
struct ContactCode;

impl Codec<ContactSet> for ContactCode {
    fn write(set: &ContactSet, w: &mut Writer) {
        w.u8(set.0);
    }
    fn read(r: &mut Reader<'_>) -> Result<ContactSet, SerialError> {
        let set = ContactSet(r.u8()?);
        if set.is_domain() {
            Ok(set)
        } else {
            Err(SerialError::Invalid(format!("contact set code {}", set.0)))
        }
    }
}

/// [`Knee`] as its `u8` code.
struct KneeCode;

impl Codec<Knee> for KneeCode {
    fn write(knee: &Knee, w: &mut Writer) {
        w.u8(knee.code());
    }
    fn read(r: &mut Reader<'_>) -> Result<Knee, SerialError> {
        Knee::from_code(r.u8()?).ok_or_else(|| SerialError::Invalid("knee code".into()))
    }
}

/// The failure as its `i32` code, 0 for none (the `failure` output's values).
struct FailureCode;

impl Codec<Option<Failure>> for FailureCode {
    fn write(failure: &Option<Failure>, w: &mut Writer) {
        w.i32(failure.map_or(0, Failure::code));
    }
    fn read(r: &mut Reader<'_>) -> Result<Option<Failure>, SerialError> {
        match r.i32()? {
            0 => Ok(None),
            c => Failure::from_code(c).map(Some).ok_or_else(|| SerialError::Invalid(format!("failure code {c}"))),
        }
    }
}

/// The two initial contact codes, each -1 (derive from the state) or 0..=3.
struct Contact0Code;

impl Codec<[i32; 2]> for Contact0Code {
    fn write(c: &[i32; 2], w: &mut Writer) {
        w.i32(c[0]);
        w.i32(c[1]);
    }
    fn read(r: &mut Reader<'_>) -> Result<[i32; 2], SerialError> {
        let c = [r.i32()?, r.i32()?];
        if c.iter().all(|v| (-1..=3).contains(v)) {
            Ok(c)
        } else {
            Err(SerialError::Invalid(format!("initial contact codes {c:?}")))
        }
    }
}
