//! The plant's `phase` codes (1 to 5) and how the walking and hybrid laws read them.
//!
//! | code | plant | laws 1 and 2 read it as |
//! |---|---|---|
//! | 1 | single support, stance foot flat, knee free | 1 |
//! | 2 | single support, stance foot rotating (on its toe or heel), knee free | 2 |
//! | 3 | single support, the swing knee locked | 3 |
//! | 4 | double support, the other knee locked | 3 |
//! | 5 | double support, the other knee free | 2 |
//!
//! **Why.** The laws 1 and 2 are single-support laws; the plant's `phase` is what they see of the
//! contact. What they take from it is whether the swing (other) knee is locked, and whether the
//! step is before or after its knee strike:
//!
//! * the gravity compensation (eq. 18) leaves `q5` out while the knee is locked (`tau5` would only
//!   load the lock): phases 3 and 4;
//! * the hybrid supervisor (eq. 27) may start an H-infinity phase only before the knee strike, and
//!   ends it there. Double support with the other knee locked (4) follows the knee strike and the
//!   ground collision, at the end of a step: after the strike, like 3. Double support with the other
//!   knee free (5) has a knee that has not struck yet (the start of a step, before the rear foot
//!   lifts): before the strike, like 2. The H-infinity law then uses its toe-rotation design, which
//!   does not assume `q1` held; neither of its single-support models knows the rear foot's contact
//!   forces, so in phase 5 it is an approximation.
//!
//! The hold law (3) reads no phase.

/// Single support, stance foot flat, knee free.
pub const FLAT: i32 = 1;
/// Single support, stance foot rotating on its toe or heel, knee free.
pub const ROTATING: i32 = 2;
/// Single support, the swing knee locked.
pub const KNEE_LOCKED: i32 = 3;
/// Double support, the other knee locked.
pub const DOUBLE_KNEE_LOCKED: i32 = 4;
/// Double support, the other knee free.
pub const DOUBLE_KNEE_FREE: i32 = 5;

/// `true` for the plant's codes, 1 to 5.
pub fn is_valid(phase: i32) -> bool {
    (FLAT..=DOUBLE_KNEE_FREE).contains(&phase)
}

/// The single-support phase that the laws 1 and 2 read `phase` as (the table above): 4 as 3, 5 as 2,
/// the others unchanged.
pub fn single_support_equivalent(phase: i32) -> i32 {
    match phase {
        DOUBLE_KNEE_LOCKED => KNEE_LOCKED,
        DOUBLE_KNEE_FREE => ROTATING,
        p => p,
    }
}

/// `true` if the swing (other) knee is locked in `phase` (3 and 4).
pub fn knee_locked(phase: i32) -> bool {
    matches!(phase, KNEE_LOCKED | DOUBLE_KNEE_LOCKED)
}

/// `true` if both feet are on the ground in `phase` (4 and 5).
pub fn double_support(phase: i32) -> bool {
    matches!(phase, DOUBLE_KNEE_LOCKED | DOUBLE_KNEE_FREE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table() {
        let read: Vec<i32> = (1..=5).map(single_support_equivalent).collect();
        assert_eq!(read, [1, 2, 3, 3, 2]);
        assert_eq!((1..=5).map(knee_locked).collect::<Vec<_>>(), [false, false, true, true, false]);
        assert_eq!((1..=5).map(double_support).collect::<Vec<_>>(), [false, false, false, true, true]);
        for p in 1..=5 {
            assert!(is_valid(p));
            // the reading keeps the knee
            assert_eq!(knee_locked(p), knee_locked(single_support_equivalent(p)));
        }
        for p in [0, 6, -1, i32::MAX] {
            assert!(!is_valid(p));
        }
    }
}
