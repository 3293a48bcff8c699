//! The hybrid state: mode labels (foot contact, knee), failures, state record, events, codes.
//!
//! The state record is plain data that the FMU serialises field by field.

/// How the stance foot touches the ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FootContact {
    /// Stance foot flat on the ground (`q1 = pi`, `qd1 = 0`).
    Flat,
    /// Stance foot rotating about its toe (`q1` free, unactuated).
    Toe,
}

impl FootContact {
    /// 0 = Flat, 1 = Toe.
    pub fn code(self) -> u8 {
        match self {
            FootContact::Flat => 0,
            FootContact::Toe => 1,
        }
    }
    /// The inverse of [`FootContact::code`] (`None` for an unknown code).
    pub fn from_code(c: u8) -> Option<Self> {
        match c {
            0 => Some(FootContact::Flat),
            1 => Some(FootContact::Toe),
            _ => None,
        }
    }
}

/// The swing knee's mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Knee {
    /// Swing knee free to flex (`q5 <= 0`).
    Free,
    /// Swing knee held straight by the lock (`q5 = 0`, eq. 5).
    Locked,
}

impl Knee {
    /// 0 = Free, 1 = Locked.
    pub fn code(self) -> u8 {
        match self {
            Knee::Free => 0,
            Knee::Locked => 1,
        }
    }
    /// The inverse of [`Knee::code`] (`None` for an unknown code).
    pub fn from_code(c: u8) -> Option<Self> {
        match c {
            0 => Some(Knee::Free),
            1 => Some(Knee::Locked),
            _ => None,
        }
    }
}

/// Why a walk ended: the failure guards and infeasible impacts ([`Failure::describe`] says more).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// Hip below `fall_height`, or torso top or swing knee below the ground.
    Fall,
    /// Swing foot on the ground with the knee free, or behind the stance toe.
    Scuff,
    /// Normal ground force at the stance foot reached zero.
    LiftOff,
    /// Tangential ground force exceeded `mu` times the normal force.
    Slip,
    /// The FRI passed behind the stance heel.
    HeelRotation,
    /// Heel-first ground contact of the swing foot (not modelled).
    HeelFirstContact,
    /// Negative normal impulse, or the rear foot pulled into the ground, at an impact.
    ImpactInfeasible,
}

impl Failure {
    /// Every failure, in declaration order.
    pub const ALL: [Failure; 7] = [
        Failure::Fall,
        Failure::Scuff,
        Failure::LiftOff,
        Failure::Slip,
        Failure::HeelRotation,
        Failure::HeelFirstContact,
        Failure::ImpactInfeasible,
    ];
    /// 1..=7 in declaration order (0 means "no failure").
    pub fn code(self) -> i32 {
        match self {
            Failure::Fall => 1,
            Failure::Scuff => 2,
            Failure::LiftOff => 3,
            Failure::Slip => 4,
            Failure::HeelRotation => 5,
            Failure::HeelFirstContact => 6,
            Failure::ImpactInfeasible => 7,
        }
    }
    /// The inverse of [`Failure::code`] (`None` for 0 and unknown codes).
    pub fn from_code(c: i32) -> Option<Self> {
        Failure::ALL.iter().copied().find(|f| f.code() == c)
    }
    /// A one-line description, for logs.
    pub fn describe(self) -> &'static str {
        match self {
            Failure::Fall => "fall: hip below fall_height, or torso top or swing knee below the ground",
            Failure::Scuff => "scuff: swing foot touched the ground with the knee free, or behind the stance toe",
            Failure::LiftOff => "lift-off: normal ground force at the stance foot reached zero",
            Failure::Slip => "slip: tangential ground force exceeded mu times the normal force",
            Failure::HeelRotation => "heel rotation: the FRI passed behind the stance heel",
            Failure::HeelFirstContact => "heel-first ground contact of the swing foot (not modelled)",
            Failure::ImpactInfeasible => {
                "infeasible impact: negative normal impulse or the rear foot pulled into the ground"
            }
        }
    }
}

/// Plain data, all pub, so the FMU can serialise it field by field.
#[derive(Clone, Debug, PartialEq)]
pub struct HybridState {
    /// Time, s.
    pub t: f64,
    /// Relative joint angles `q1..q6`, rad.
    pub q: [f64; 6],
    /// Joint rates, rad/s.
    pub qd: [f64; 6],
    /// Stance foot contact of the current mode.
    pub foot: FootContact,
    /// Swing knee of the current mode.
    pub knee: Knee,
    /// Ground collisions so far.
    pub step: u32,
    /// World position of the stance toe along the slope, m.
    pub toe_y: f64,
    /// Time of the last event (discrete transition or failure), s.
    pub last_event_time: f64,
    /// The failure that ended the walk, if any.
    pub failure: Option<Failure>,
}

/// The kinds of event (discrete transition) of the automaton.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// The FRI passed the toe: the flat stance foot starts rotating about its toe.
    FootRotation,
    /// The stance heel reached the ground (inelastic heel strike).
    HeelContact,
    /// The swing knee reached full extension and locked (inelastic knee strike).
    KneeStrike,
    /// The swing foot reached the ground: impact and relabelling of the legs (a new step).
    GroundCollision,
    /// A failure ended the walk.
    Failure(Failure),
}

/// A logged event: its time, kind and a human-readable account.
#[derive(Clone, Debug)]
pub struct Event {
    /// Event time, s.
    pub t: f64,
    /// What happened.
    pub kind: EventKind,
    /// Details (impulses, energies, the failure's cause), for logs.
    pub message: String,
}
