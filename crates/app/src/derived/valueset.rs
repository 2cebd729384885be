//! A value set with the box of the Nyquist plane that holds it, for the views' ranges.

use num_complex::Complex64;
use robust_servo_core::analysis::ValueSet;

/// Points per edge image sampled for a value set's bounding box, and the box's padding
/// relative to its diagonal (a chord of 48 points cuts inside an arc by at most 0.3 %).
const BBOX_POINTS: usize = 48;
const BBOX_PAD_REL: f64 = 0.01;

/// A box of the Nyquist plane that contains a value set: (lower left, upper right)
/// ([`ValueSet::bounding_box`] at [`BBOX_POINTS`] points per edge, padded by
/// [`BBOX_PAD_REL`]).
pub fn value_set_bbox(value_set: &ValueSet) -> (Complex64, Complex64) {
    value_set.bounding_box(BBOX_POINTS, BBOX_PAD_REL)
}

/// A value set and a box of the Nyquist plane that contains it ([`value_set_bbox`]),
/// computed once per lambda: one value set of the ribbon.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxedValueSet {
    pub value_set: ValueSet,
    /// (lower left, upper right).
    pub bbox: (Complex64, Complex64),
}

impl BoxedValueSet {
    pub fn new(value_set: ValueSet) -> Self {
        let bbox = value_set_bbox(&value_set);
        Self { value_set, bbox }
    }
}
