//! The controller FMU's serialised state: [`ControllerRecord`], its fields in the order of the
//! bytes, and the conversions from and to the model.

use super::*;
use fmi::serial::Codec;
use plant::params::Params;

fmi::serial_record! {
    /// The serialised controller FMU (`STATE_VERSION` 7): these fields, in this order, are the
    /// bytes. The resources are not in it: they are read again from `resource_dir`; nor is the hold
    /// law's feedforward: it is computed again from the latched pose and the model copy.
    #[derive(Clone, Debug, PartialEq)]
    pub(crate) struct ControllerRecord {
        kp4: f64,
        kd4: f64,
        kp6: f64,
        kd6: f64,
        torso_setpoint: f64,
        theta6_setpoint: f64,
        phi: f64,
        phi0: f64,
        gravity_compensation: bool,
        m: [f64; 6],
        l: [f64; 6],
        c: [f64; 6],
        inertia: [f64; 6],
        g0: f64,
        inputs: InputRecord,
        law: i32,
        basin_c: f64,
        reference: ReferenceKind as ReferenceCode,
        t: f64,
        /// The `resources/` folder, empty if none was given.
        resource_dir: String,
        /// The supervisor's last step, `i32::MIN` if none ...
        last_step: i32,
        /// ... and whether it has one.
        has_last_step: bool,
        pending: bool,
        switches: u32,
        /// The H-infinity phase under way, if any.
        hinf: Option<PlanRecord>,
        kp_hold: f64,
        kd_hold: f64,
        /// The model copy's ankle spring.
        k0: f64,
        km: f64,
        /// The pose the hold law latched, if it did.
        hold: Option<[f64; 6]>,
        /// The swing-leg loops (`controller::swing::PARAMETERS` order).
        swing: [f64; 10],
        /// The gravity compensation's toe term gain.
        gc_toe: f64,
        /// The slope schedule (`controller::slope_schedule::PARAMETERS` order).
        slope_schedule: [f64; 2],
        /// The start mode on or off and its parameters (`controller::start::PARAMETERS` order).
        start_enabled: bool,
        start: [f64; 11],
        /// The supervisor's start mode: 0 none, 1 the start under way, 2 its first step ...
        start_mode: i32,
        /// ... and its data: the start's `t0`, `theta3`, `n0` (mode 1), or the first step's number
        /// in the first entry (mode 2).
        start_data: [f64; 3],
        /// The supervisor's hand-back distance.
        basin_c_out: f64,
        /// The torque allocation: its scope's code (`qp`) and its limits
        /// (`controller::allocation::AllocationParams::NAMES` order).
        qp: i32,
        allocation: [f64; 4],
        /// Steps of the walking law after the start's first step.
        settle_steps: i32,
    }
}

fmi::serial_record! {
    /// The inputs from the plant.
    #[derive(Clone, Debug, PartialEq)]
    struct InputRecord {
        q: [f64; 6],
        qd: [f64; 6],
        phase: i32,
        step: i32,
    }
    check = InputRecord::check;
}

fmi::serial_record! {
    /// An H-infinity phase: its start and departure state (the plan is rebuilt from them and
    /// the resources).
    #[derive(Clone, Debug, PartialEq)]
    struct PlanRecord {
        t0: f64,
        from_q: [f64; 6],
        from_qd: [f64; 6],
    }
}

impl InputRecord {
    /// The phase is one of the plant's, the coordinates finite.
    fn check(&self) -> Result<(), SerialError> {
        if !controller::phase::is_valid(self.phase) {
            return Err(SerialError::Invalid(format!("phase {}", self.phase)));
        }
        if !self.q.iter().chain(&self.qd).all(|x| x.is_finite()) {
            return Err(SerialError::Invalid("non-finite input value".into()));
        }
        Ok(())
    }
}

/// [`ReferenceKind`] as its `i32` code.
struct ReferenceCode;

impl Codec<ReferenceKind> for ReferenceCode {
    fn write(reference: &ReferenceKind, w: &mut Writer) {
        w.i32(reference.code());
    }
    fn read(r: &mut Reader<'_>) -> Result<ReferenceKind, SerialError> {
        ReferenceKind::from_code(r.i32()?).ok_or_else(|| SerialError::Invalid("reference".into()))
    }
}

impl ControllerRecord {
    pub(crate) fn of(fmu: &ControllerFmu) -> Self {
        let ControllerFmu {
            controller,
            q,
            qd,
            phase,
            step,
            parts: _,
            law,
            settings,
            resource_dir,
            resources: _,
            hybrid: _,
            supervisor,
            t,
            hybrid_output: _,
            hold_gains,
            hold,
            hold_preview: _,
            hold_tau: _,
            gains_file: _,
        } = fmu;
        let ControllerParams {
            kp4,
            kd4,
            kp6,
            kd6,
            torso_setpoint,
            theta6_setpoint,
            phi,
            phi0,
            gravity_compensation,
            gc_toe,
            model,
            swing,
            slope_schedule,
        } = controller.params.clone();
        // The model copy's phi is `phi`; its other fields are not parameters of the FMU.
        let Params { m, l, c, inertia, g0, k0, km, .. } = model;
        let SupervisorState { mode, step: last_step, pending, switches } = *supervisor;
        let hinf = match mode {
            Mode::Hinf(plan) => Some(PlanRecord { t0: plan.t0(), from_q: plan.from_q, from_qd: plan.from_qd }),
            _ => None,
        };
        let (start_mode, start_data) = match mode {
            Mode::Start(o) => (1, [o.t0, o.theta3, o.n0]),
            Mode::StartStep { first } => (2, [first as f64, 0.0, 0.0]),
            _ => (0, [0.0; 3]),
        };
        ControllerRecord {
            kp4,
            kd4,
            kp6,
            kd6,
            torso_setpoint,
            theta6_setpoint,
            phi,
            phi0,
            gravity_compensation,
            m,
            l,
            c,
            inertia,
            g0,
            inputs: InputRecord { q: *q, qd: *qd, phase: *phase, step: *step },
            law: *law,
            basin_c: settings.c,
            reference: settings.reference,
            t: *t,
            resource_dir: resource_dir.as_ref().map_or(String::new(), |p| p.to_string_lossy().into_owned()),
            last_step: last_step.unwrap_or(i32::MIN),
            has_last_step: last_step.is_some(),
            pending,
            switches,
            hinf,
            kp_hold: hold_gains.kp,
            kd_hold: hold_gains.kd,
            k0,
            km,
            hold: hold.as_ref().map(|h| h.pose),
            swing: swing.values(),
            gc_toe,
            slope_schedule: slope_schedule.values(),
            start_enabled: settings.start.enabled,
            start: settings.start.values(),
            start_mode,
            start_data,
            basin_c_out: settings.c_out,
            qp: settings.allocation.apply.code(),
            allocation: settings.allocation.values(),
            settle_steps: settings.settle_steps,
        }
    }

    /// The model of the record: the resources are loaded from `resource_dir`, the hybrid law
    /// and its H-infinity plan rebuilt; a law without its resources is refused.
    pub(crate) fn into_model(self) -> Result<ControllerFmu, SerialError> {
        let ControllerRecord {
            kp4,
            kd4,
            kp6,
            kd6,
            torso_setpoint,
            theta6_setpoint,
            phi,
            phi0,
            gravity_compensation,
            m,
            l,
            c,
            inertia,
            g0,
            inputs: InputRecord { q, qd, phase, step },
            law,
            basin_c,
            reference,
            t,
            resource_dir,
            last_step,
            has_last_step,
            pending,
            switches,
            hinf,
            kp_hold,
            kd_hold,
            k0,
            km,
            hold,
            swing,
            gc_toe,
            slope_schedule,
            start_enabled,
            start,
            start_mode,
            start_data,
            basin_c_out,
            qp,
            allocation,
            settle_steps,
        } = self;
        let mut fmu = ControllerFmu { q, qd, phase, step, law, t, ..ControllerFmu::default() };
        let p = &mut fmu.controller.params;
        (p.kp4, p.kd4, p.kp6, p.kd6, p.torso_setpoint, p.theta6_setpoint, p.phi, p.phi0) =
            (kp4, kd4, kp6, kd6, torso_setpoint, theta6_setpoint, phi, phi0);
        (p.gravity_compensation, p.gc_toe) = (gravity_compensation, gc_toe);
        (p.model.m, p.model.l, p.model.c, p.model.inertia, p.model.g0, p.model.phi) = (m, l, c, inertia, g0, phi);
        (p.model.k0, p.model.km) = (k0, km);
        p.swing = controller::swing::SwingShaping::from_values(swing);
        p.slope_schedule = controller::slope_schedule::SlopeSchedule::from_values(slope_schedule);
        fmu.hold_gains = HoldGains { kp: kp_hold, kd: kd_hold };
        fmu.settings.c = basin_c;
        fmu.settings.reference = reference;
        fmu.settings.start = controller::start::StartParams::from_values(start_enabled, start);
        fmu.settings.c_out = basin_c_out;
        fmu.settings.settle_steps = settle_steps;
        fmu.settings.allocation.apply = controller::allocation::AllocationScope::from_code(qp)
            .ok_or_else(|| SerialError::Invalid(format!("qp {qp}")))?;
        for (i, v) in allocation.into_iter().enumerate() {
            *fmu.settings.allocation.value_mut(i) = v;
        }
        if !resource_dir.is_empty() {
            fmu.resources = load_resources(Path::new(&resource_dir));
            fmu.resource_dir = Some(PathBuf::from(resource_dir));
        }
        fmu.supervisor = SupervisorState {
            step: has_last_step.then_some(last_step),
            pending,
            switches,
            ..SupervisorState::default()
        };
        if ![LAW_PD, LAW_HYBRID, LAW_HOLD].contains(&law) {
            return Err(SerialError::Invalid(format!("law {law}")));
        }
        if let Some(pose) = hold {
            if law != LAW_HOLD {
                return Err(SerialError::Invalid("a latched pose without the hold law".into()));
            }
            if !pose.iter().all(|x| x.is_finite()) {
                return Err(SerialError::Invalid("non-finite latched pose".into()));
            }
            fmu.hold = Some(HoldPose::latch(&fmu.controller.params, &pose));
        }
        fmu.build_hybrid().map_err(|e| SerialError::Invalid(e.message))?;
        if let Some(PlanRecord { t0, from_q, from_qd }) = hinf {
            let h = fmu
                .hybrid
                .as_ref()
                .ok_or_else(|| SerialError::Invalid("an H-infinity phase without the hybrid law".into()))?;
            fmu.supervisor.mode = Mode::Hinf(h.plan(t0, &from_q, &from_qd));
        }
        let start_mode = match start_mode {
            0 => None,
            1 if start_data.iter().all(|x| x.is_finite()) => Some(Mode::Start(controller::start::StartOrigin {
                t0: start_data[0],
                theta3: start_data[1],
                n0: start_data[2],
            })),
            2 if start_data[0].fract() == 0.0 && start_data[0].abs() < i32::MAX as f64 => {
                Some(Mode::StartStep { first: start_data[0] as i32 })
            }
            _ => return Err(SerialError::Invalid(format!("start mode {start_mode}"))),
        };
        if let Some(m) = start_mode {
            if fmu.hybrid.is_none() || !matches!(fmu.supervisor.mode, Mode::Pd) {
                return Err(SerialError::Invalid(
                    "a start mode without the hybrid law, or with an H-infinity phase".into(),
                ));
            }
            fmu.supervisor.mode = m;
        }
        Ok(fmu)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A `resources/` folder for [`changed`]'s parameters: the project's gains and its cycle
    /// relabelled as made with those parameters (the serialisation does not care what cycle it is).
    fn changed_resources() -> PathBuf {
        static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
        DIR.get_or_init(|| {
            let ours = Path::new(env!("CARGO_MANIFEST_DIR")).join("../resources");
            let dir = std::env::temp_dir().join(format!("biped-controller-state-test-{}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::copy(ours.join(GAINS_FILE), dir.join(GAINS_FILE)).unwrap();
            let text = std::fs::read_to_string(ours.join(CYCLE_FILE)).unwrap();
            let mut cycle = LimitCycleSamples::from_json(&text).unwrap();
            let pd = ControllerRecord { law: LAW_PD, hinf: None, resource_dir: String::new(), ..changed_on(&dir) };
            cycle.controller = controller::cycle::made_with(&pd.into_model().unwrap().controller.params);
            std::fs::write(dir.join(CYCLE_FILE), serde_json::to_string(&cycle).unwrap()).unwrap();
            dir
        })
        .clone()
    }

    /// A state in which every serialised field but `hold` differs from the default's: law 2 in an
    /// H-infinity phase, on [`changed_resources`].
    fn changed() -> ControllerRecord {
        changed_on(&changed_resources())
    }

    fn changed_on(resources: &Path) -> ControllerRecord {
        let p = ControllerParams::default();
        let x = plant::params::WALKING_GAIT_X0;
        let (q, qd): ([f64; 6], [f64; 6]) =
            (std::array::from_fn(|i| x[i] + 0.01), std::array::from_fn(|i| x[6 + i] - 0.01));
        ControllerRecord {
            kp4: p.kp4 + 1.0,
            kd4: p.kd4 + 1.0,
            kp6: p.kp6 + 1.0,
            kd6: p.kd6 + 1.0,
            torso_setpoint: p.torso_setpoint + 0.1,
            theta6_setpoint: p.theta6_setpoint + 0.1,
            phi: p.phi + 0.01,
            phi0: p.phi0 - 0.01,
            gravity_compensation: !p.gravity_compensation,
            m: p.model.m.map(|v| v + 0.1),
            l: p.model.l.map(|v| v + 0.01),
            c: p.model.c.map(|v| v + 0.01),
            inertia: p.model.inertia.map(|v| v + 0.1),
            g0: 9.7,
            inputs: InputRecord { q, qd, phase: 2, step: 4 },
            law: LAW_HYBRID,
            basin_c: 0.2,
            reference: ReferenceKind::CycleBlend,
            t: 0.5,
            resource_dir: resources.to_string_lossy().into_owned(),
            last_step: 3,
            has_last_step: true,
            pending: true,
            switches: 2,
            hinf: Some(PlanRecord { t0: 0.375, from_q: q.map(|v| v + 0.02), from_qd: qd.map(|v| v + 0.02) }),
            kp_hold: 900.0,
            kd_hold: 40.0,
            k0: -30.0,
            km: 45.0,
            hold: None,
            swing: controller::swing::SwingShaping {
                kp_hip: 100.0,
                kd_hip: 5.0,
                hip_h: 2.0,
                hip_c: 0.1,
                hip_b: 0.3,
                kp_knee: 50.0,
                kd_knee: 2.0,
                knee_flex: -0.5,
                knee_switch: 0.2,
                knee_switch_width: 0.01,
            }
            .values(),
            gc_toe: 0.5,
            slope_schedule: [8.0, -1.5],
            start_enabled: false,
            start: controller::start::StartParams::default().values().map(|v| v * 0.5),
            start_mode: 0,
            start_data: [0.0; 3],
            basin_c_out: 0.04,
            qp: 2,
            allocation: [0.5, 10.0, 0.02, 120.0],
            settle_steps: 2,
        }
    }

    /// [`changed`] in the supervisor's start mode (`start_mode` 1, or its first step, 2), no
    /// H-infinity phase.
    fn changed_start(mode: i32) -> ControllerRecord {
        let data = if mode == 1 { [0.125, 1.25, 210.5] } else { [5.0, 0.0, 0.0] };
        ControllerRecord { hinf: None, start_mode: mode, start_data: data, ..changed() }
    }

    /// [`changed`] under the hold law with a latched pose (the section 4.2 start), no H-infinity phase.
    fn changed_hold() -> ControllerRecord {
        let x = plant::params::WALKING_GAIT_X0;
        let pose = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3];
        ControllerRecord {
            law: LAW_HOLD,
            hinf: None,
            hold: Some(pose),
            inputs: InputRecord { q: x.map(|v| v + 0.01)[..6].try_into().unwrap(), ..changed().inputs },
            ..changed()
        }
    }

    /// The record through the model and back, and through the bytes and back; every cut refused.
    fn round_trip(changed: &ControllerRecord) {
        let model = changed.clone().into_model().unwrap();
        let mut w = Writer::new();
        model.serialize(&mut w);
        let bytes = w.into_bytes();
        assert_eq!(bytes, self::bytes(changed));
        let mut r = Reader::new(&bytes);
        let back = ControllerFmu::deserialize(&mut r).unwrap();
        r.finish().unwrap();
        assert_eq!(&ControllerRecord::of(&back), changed);
        for cut in 0..bytes.len() {
            assert!(ControllerFmu::deserialize(&mut Reader::new(&bytes[..cut])).is_err(), "accepted {cut} bytes");
        }
    }

    fn bytes(r: &ControllerRecord) -> Vec<u8> {
        let mut w = Writer::new();
        r.write(&mut w);
        w.into_bytes()
    }

    #[test]
    fn serialised_state_round_trips_with_every_field_changed() {
        let changed = changed();
        let default = ControllerRecord::of(&ControllerFmu::default());
        // the start mode and an H-infinity phase exclude each other: `changed_start` below
        assert_eq!(changed.same_fields(&default), vec!["hold", "start_mode", "start_data"]);
        assert_eq!(changed.inputs.same_fields(&default.inputs), Vec::<&str>::new());
        assert_ne!(ReferenceKind::CycleBlend, ReferenceKind::default());
        round_trip(&changed);
        // the latched pose: under the hold law, whose feedforward is computed again from it
        let hold = changed_hold();
        assert!(!hold.same_fields(&default).contains(&"hold"));
        round_trip(&hold);
        let model = hold.clone().into_model().unwrap();
        let h = model.hold.as_ref().unwrap();
        assert_eq!(h.pose, hold.hold.unwrap());
        assert_eq!(h, &HoldPose::latch(&model.controller.params, &h.pose));
        assert_eq!(model.controller.params.model.k0, -30.0);
        for mode in [1, 2] {
            let st = changed_start(mode);
            assert!(st.start_mode != default.start_mode && st.start_data != default.start_data);
            round_trip(&st);
        }
        let model = changed_start(1).into_model().unwrap();
        let o = controller::start::StartOrigin { t0: 0.125, theta3: 1.25, n0: 210.5 };
        assert_eq!(model.supervisor.mode, Mode::Start(o));
        assert_eq!(changed_start(2).into_model().unwrap().supervisor.mode, Mode::StartStep { first: 5 });
    }

    #[test]
    fn serialised_state_refuses_what_the_model_cannot_be() {
        let refused = |r: ControllerRecord| ControllerFmu::deserialize(&mut Reader::new(&bytes(&r))).unwrap_err();
        let c = changed();
        assert_eq!(
            refused(ControllerRecord { inputs: InputRecord { phase: 6, ..c.inputs.clone() }, ..c.clone() }),
            SerialError::Invalid("phase 6".into())
        );
        assert_eq!(
            refused(ControllerRecord { inputs: InputRecord { phase: 0, ..c.inputs.clone() }, ..c.clone() }),
            SerialError::Invalid("phase 0".into())
        );
        let mut nan = c.clone();
        nan.inputs.qd[1] = f64::NAN;
        assert_eq!(refused(nan), SerialError::Invalid("non-finite input value".into()));
        assert_eq!(refused(ControllerRecord { law: 4, ..c.clone() }), SerialError::Invalid("law 4".into()));
        let h = changed_hold();
        assert_eq!(
            refused(ControllerRecord { law: LAW_PD, ..h.clone() }),
            SerialError::Invalid("a latched pose without the hold law".into())
        );
        assert_eq!(
            refused(ControllerRecord { hold: Some([f64::NAN; 6]), ..h.clone() }),
            SerialError::Invalid("non-finite latched pose".into())
        );
        assert_eq!(
            refused(ControllerRecord { start_mode: 3, ..changed_start(1) }),
            SerialError::Invalid("start mode 3".into())
        );
        assert_eq!(
            refused(ControllerRecord { start_data: [f64::NAN, 0.0, 0.0], ..changed_start(1) }),
            SerialError::Invalid("start mode 1".into())
        );
        assert_eq!(
            refused(ControllerRecord { start_mode: 1, ..c.clone() }),
            SerialError::Invalid("a start mode without the hybrid law, or with an H-infinity phase".into())
        );
        let pd = ControllerRecord { law: LAW_PD, ..c.clone() };
        assert_eq!(refused(pd), SerialError::Invalid("an H-infinity phase without the hybrid law".into()));
        let no_resources = ControllerRecord { resource_dir: String::new(), ..c.clone() };
        assert!(matches!(refused(no_resources), SerialError::Invalid(m) if m.contains("needs the FMU's resources")));
        let mut b = bytes(&c);
        // the reference code follows 8 reals, the flag, 4 arrays, g0, the inputs, law and C
        let at = 8 * 8 + 1 + 4 * 52 + 8 + 2 * 52 + 2 * 4 + 4 + 8;
        assert_eq!(b[at..at + 4], ReferenceKind::CycleBlend.code().to_le_bytes());
        b[at..at + 4].copy_from_slice(&0i32.to_le_bytes());
        assert_eq!(
            ControllerFmu::deserialize(&mut Reader::new(&b)).unwrap_err(),
            SerialError::Invalid("reference".into())
        );
    }
}
