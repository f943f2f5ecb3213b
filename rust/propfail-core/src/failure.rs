//! Which propellers are lost: any subset of the four, as a bit mask.

use crate::error::ParamError;

/// A set of lost propellers. Bit `i` (0-based) set means propeller `i + 1` is lost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct LostSet(u8);

impl LostSet {
    /// No propeller lost.
    pub const NONE: LostSet = LostSet(0);
    /// The paper's one-lost case (Section III-A): propeller 4.
    pub const PAPER_ONE: LostSet = LostSet(0b1000);
    /// The paper's two-opposing-lost case (III-B): propellers 2 and 4.
    pub const PAPER_TWO: LostSet = LostSet(0b1010);
    /// The paper's three-lost case (III-C): propellers 2, 3 and 4.
    pub const PAPER_THREE: LostSet = LostSet(0b1110);

    /// From 1-based propeller numbers as in Fig. 2, e.g. `&[2, 4]`.
    pub fn from_propellers(props: &[i64]) -> Result<Self, ParamError> {
        let mut bits = 0u8;
        for &p in props {
            if !(1..=4).contains(&p) {
                return Err(ParamError::new("lost", format!("propeller numbers must be in 1..=4, got {p}")));
            }
            let bit = 1u8 << (p - 1);
            if bits & bit != 0 {
                return Err(ParamError::new("lost", format!("propeller {p} listed twice")));
            }
            bits |= bit;
        }
        Ok(LostSet(bits))
    }

    pub fn from_bits(bits: u8) -> Result<Self, ParamError> {
        if bits > 0b1111 {
            return Err(ParamError::new("lost", format!("bit mask must be < 16, got {bits}")));
        }
        Ok(LostSet(bits))
    }

    pub fn bits(self) -> u8 {
        self.0
    }

    /// Is propeller `i` (0-based) lost?
    pub fn is_lost(self, i: usize) -> bool {
        self.0 & (1 << i) != 0
    }

    pub fn count(self) -> u32 {
        self.0.count_ones()
    }

    /// 1-based propeller numbers, ascending.
    pub fn propellers(self) -> Vec<usize> {
        (0..4).filter(|&i| self.is_lost(i)).map(|i| i + 1).collect()
    }

    /// 1.0 for lost, 0.0 for working, per propeller.
    pub fn mask(self) -> [f64; 4] {
        std::array::from_fn(|i| if self.is_lost(i) { 1.0 } else { 0.0 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_rejects() {
        assert_eq!(LostSet::from_propellers(&[2, 4]).unwrap(), LostSet::PAPER_TWO);
        assert_eq!(LostSet::from_propellers(&[4, 3, 2]).unwrap().propellers(), vec![2, 3, 4]);
        assert_eq!(LostSet::from_propellers(&[5]).unwrap_err().field, "lost");
        assert!(LostSet::from_propellers(&[1, 1]).is_err());
        assert!(LostSet::from_bits(16).is_err());
    }
}
