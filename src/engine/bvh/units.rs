//! Length units of BVH files, inferred from the length of a known bone.

/// Typical shoulder-to-elbow length of an adult (joint centres, about 0.18 of the height).
pub const TYPICAL_UPPER_ARM_M: f64 = 0.30;
/// Upper-arm lengths accepted as human: from a child of about 1 m to beyond the tallest
/// adults (0.19 * 2.3 m).
pub const PLAUSIBLE_UPPER_ARM_M: [f64; 2] = [0.18, 0.45];

/// Length units found in BVH files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LengthUnit {
    Metre,
    Centimetre,
    Millimetre,
    Inch,
    /// The CMU ASF unit, 1/0.45 inch (used by the CMU BVH conversions).
    CmuAsf,
}

impl LengthUnit {
    pub const ALL: [LengthUnit; 5] = [
        LengthUnit::Metre,
        LengthUnit::Centimetre,
        LengthUnit::Millimetre,
        LengthUnit::Inch,
        LengthUnit::CmuAsf,
    ];

    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::Metre => 1.0,
            LengthUnit::Centimetre => 0.01,
            LengthUnit::Millimetre => 0.001,
            LengthUnit::Inch => 0.0254,
            LengthUnit::CmuAsf => 0.0254 / 0.45,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            LengthUnit::Metre => "metre",
            LengthUnit::Centimetre => "centimetre",
            LengthUnit::Millimetre => "millimetre",
            LengthUnit::Inch => "inch",
            LengthUnit::CmuAsf => "CMU ASF unit (1/0.45 inch)",
        }
    }

    /// The unit that makes an upper arm of `length` file units closest (in ratio) to
    /// [`TYPICAL_UPPER_ARM_M`], if that length is within [`PLAUSIBLE_UPPER_ARM_M`].
    pub fn from_upper_arm(length: f64) -> Option<Self> {
        let misfit = |u: &LengthUnit| (length * u.metres() / TYPICAL_UPPER_ARM_M).ln().abs();
        let best = Self::ALL
            .into_iter()
            .filter(|u| misfit(u).is_finite())
            .min_by(|a, b| misfit(a).total_cmp(&misfit(b)))?;
        let metres = length * best.metres();
        (PLAUSIBLE_UPPER_ARM_M[0]..=PLAUSIBLE_UPPER_ARM_M[1])
            .contains(&metres)
            .then_some(best)
    }
}
