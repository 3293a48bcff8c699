//! The hybrid state: mode labels (foot contact, knee), failures, state record, events, codes.
//!
//! The state record is plain data that the FMU serialises field by field.

use crate::multicontact::ContactSet;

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
    /// The legs would have to swap roles with the other knee bent: the swing foot struck the ground
    /// with its knee free and the stance foot left it, or the stance foot lifted off in double support
    /// with the other knee bent (the model's stance leg is rigid). A touchdown with the knee bent that
    /// keeps the stance foot on the ground is a double support, not a scuff.
    Scuff,
    /// Normal ground force at the stance foot reached zero.
    LiftOff,
    /// Tangential ground force exceeded `mu` times the normal force.
    Slip,
    /// Retired (code kept): the FRI behind the stance heel; now the flat foot's toe lifts and the
    /// foot rotates about its heel.
    HeelRotation,
    /// Retired (code kept): a heel-first landing; now a heel touchdown.
    HeelFirstContact,
    /// No post-impact contact set has compressive impulses and separating released points (a
    /// sticking impact that would pull a point: this rigid, no-slip model has no sliding impact), or
    /// no contact set is consistent at all (the contact events cycle at one instant).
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
    /// A short name, one word in kebab case (`fall`, `scuff`, `lift-off`, `slip`, `heel-rotation`,
    /// `heel-first-contact`, `infeasible-impact`): the `failure` column of a sweep's table.
    pub fn name(self) -> &'static str {
        match self {
            Failure::Fall => "fall",
            Failure::Scuff => "scuff",
            Failure::LiftOff => "lift-off",
            Failure::Slip => "slip",
            Failure::HeelRotation => "heel-rotation",
            Failure::HeelFirstContact => "heel-first-contact",
            Failure::ImpactInfeasible => "infeasible-impact",
        }
    }
    /// A one-line description, for logs.
    pub fn describe(self) -> &'static str {
        match self {
            Failure::Fall => "fall: hip below fall_height, or torso top or swing knee below the ground",
            Failure::Scuff => "scuff: the legs would swap roles with the other knee bent (the stance leg is rigid)",
            Failure::LiftOff => "lift-off: the last point on the ground lost its normal force (the robot leaves the ground)",
            Failure::Slip => "slip: tangential ground force exceeded mu times the normal force",
            Failure::HeelRotation => "heel rotation (retired code): the FRI passed behind the stance heel",
            Failure::HeelFirstContact => "heel-first contact (retired code)",
            Failure::ImpactInfeasible => {
                "infeasible contact: no contact set after the impact has compressive impulses and separating released points, or none is consistent"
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
    /// The points on the ground (the stance foot's code in the low two bits, the other foot's in the
    /// high two: [`ContactSet`]).
    pub contact: ContactSet,
    /// Swing knee of the current mode.
    pub knee: Knee,
    /// Steps so far: the legs' swaps (at a ground collision, or by a lift-off in double support).
    pub step: u32,
    /// World position of the stance toe along the slope, m, while the stance toe is on the ground.
    pub toe_y: f64,
    /// World position of the stance heel along the slope, m, while the stance foot stands on its heel
    /// alone (the heel is then the chain's pivot and the toe moves; unused otherwise).
    pub heel_y: f64,
    /// Time of the last event (discrete transition or failure), s.
    pub last_event_time: f64,
    /// The failure that ended the walk, if any.
    pub failure: Option<Failure>,
}

impl HybridState {
    /// The stance foot's contact in the single-support terms: `Flat` with heel and toe on the
    /// ground, else `Toe` (on its toe, or on its heel alone: see `contact`).
    pub fn foot(&self) -> FootContact {
        if self.contact.stance_code() == 3 {
            FootContact::Flat
        } else {
            FootContact::Toe
        }
    }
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
    /// The swing foot reached the ground and the rear foot left it at the impact: relabelling of the
    /// legs (a new step), the paper's collision.
    GroundCollision,
    /// A point struck the ground and the legs kept their roles: the other foot landing into double
    /// support, or a foot slap (the free point of a rotating foot reaching the ground) in double
    /// support or on a foot standing on its heel.
    Touchdown,
    /// A point left the ground with no velocity jump (its normal force reached zero): the flat stance
    /// foot's toe (rotation about the heel), a point of the other foot in double support.
    LiftOff,
    /// The stance foot left the ground in double support: the legs swap roles by the relabelling
    /// (eq. 13-14) with no impact (a new step).
    LegSwap,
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
