//! Min / median / max, the way every bench figure is reported.

use serde_json::json;

/// Min, median and max of a measurement (the median of an even count is
/// the upper of the two middle values: always a measured one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Spread {
    /// NaN for no values (never measured).
    pub fn of(mut v: Vec<f64>) -> Spread {
        v.sort_by(f64::total_cmp);
        match (v.first(), v.last()) {
            (Some(&min), Some(&max)) => Spread {
                min,
                median: v[v.len() / 2],
                max,
            },
            _ => Spread {
                min: f64::NAN,
                median: f64::NAN,
                max: f64::NAN,
            },
        }
    }

    pub fn overlaps(&self, other: &Spread) -> bool {
        self.min <= other.max && other.min <= self.max
    }

    pub(super) fn to_json(self) -> serde_json::Value {
        json!({"min": self.min, "median": self.median, "max": self.max})
    }
}
