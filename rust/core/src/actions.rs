//! Discrete action tables: index -> continuous action vector (paper section 5.1, CarRacing).

use crate::error::{CoreError, Result};

/// A table mapping a discrete index to a continuous action of `dim` components.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionTable {
    dim: usize,
    values: Vec<f32>,
}

/// Names of the default CarRacing actions, in table order.
pub const CAR_RACING_NAMES: [&str; 9] = [
    "nothing",
    "left",
    "right",
    "gas",
    "left+gas",
    "right+gas",
    "half-left+gas",
    "half-right+gas",
    "brake",
];

/// The default CarRacing table, [steer, gas, brake] per row: richer than gymnasium's 5 actions
/// (steering with and without gas, at two strengths, gas, brake, nothing).
pub const CAR_RACING_DEFAULT: [[f32; 3]; 9] = [
    [0.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [-1.0, 0.5, 0.0],
    [1.0, 0.5, 0.0],
    [-0.5, 0.5, 0.0],
    [0.5, 0.5, 0.0],
    [0.0, 0.0, 0.8],
];

/// CarRacing's action bounds: steer in [-1, 1], gas and brake in [0, 1].
pub const CAR_RACING_LOW: [f32; 3] = [-1.0, 0.0, 0.0];
pub const CAR_RACING_HIGH: [f32; 3] = [1.0, 1.0, 1.0];

impl ActionTable {
    /// Build a table from row-major `values` (`n * dim`), checking every entry against `low`/`high`.
    pub fn new(values: Vec<f32>, dim: usize, low: &[f32], high: &[f32]) -> Result<Self> {
        if dim == 0 {
            return Err(CoreError::invalid("action_table", "rows of width 0", "rows of width >= 1"));
        }
        if values.is_empty() || values.len() % dim != 0 {
            return Err(CoreError::invalid(
                "action_table",
                format!("{} values", values.len()),
                format!("a non-empty table with rows of {dim} values"),
            ));
        }
        if low.len() != dim || high.len() != dim {
            return Err(CoreError::invalid(
                "action_table",
                format!("bounds of length {}/{}", low.len(), high.len()),
                format!("bounds of length {dim}"),
            ));
        }
        for (i, row) in values.chunks(dim).enumerate() {
            for (j, &v) in row.iter().enumerate() {
                if !v.is_finite() || v < low[j] || v > high[j] {
                    return Err(CoreError::invalid(
                        "action_table",
                        format!("row {i} component {j} = {v}"),
                        format!("finite values in [{}, {}]", low[j], high[j]),
                    ));
                }
            }
        }
        Ok(ActionTable { dim, values })
    }

    /// The default CarRacing table ([`CAR_RACING_DEFAULT`]).
    pub fn car_racing() -> Self {
        ActionTable { dim: 3, values: CAR_RACING_DEFAULT.iter().flatten().copied().collect() }
    }

    pub fn len(&self) -> usize {
        self.values.len() / self.dim
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// The continuous action for discrete index `i`.
    pub fn get(&self, i: usize) -> Result<&[f32]> {
        if i >= self.len() {
            return Err(CoreError::invalid("action", i, format!("an integer in [0, {})", self.len())));
        }
        Ok(&self.values[i * self.dim..(i + 1) * self.dim])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_table_is_within_car_racing_bounds() {
        let t = ActionTable::car_racing();
        assert_eq!(t.len(), CAR_RACING_NAMES.len());
        let again = ActionTable::new(t.values().to_vec(), 3, &CAR_RACING_LOW, &CAR_RACING_HIGH).unwrap();
        assert_eq!(again, t);
        assert_eq!(t.get(8).unwrap(), &[0.0, 0.0, 0.8]);
    }

    #[test]
    fn rejects_out_of_range_and_ragged_tables() {
        assert!(ActionTable::new(vec![0.0, 2.0, 0.0], 3, &CAR_RACING_LOW, &CAR_RACING_HIGH).is_err());
        assert!(ActionTable::new(vec![0.0, 0.0], 3, &CAR_RACING_LOW, &CAR_RACING_HIGH).is_err());
        assert!(ActionTable::new(vec![f32::NAN, 0.0, 0.0], 3, &CAR_RACING_LOW, &CAR_RACING_HIGH).is_err());
        assert!(ActionTable::car_racing().get(9).is_err());
    }
}
