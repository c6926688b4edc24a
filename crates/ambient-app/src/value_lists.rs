//! Parsing of value lists on the command line: `1.5`, `0,30,60` or `start:stop:step`.

/// A parsed list of values.
#[derive(Clone, Debug, PartialEq)]
pub struct Values(pub Vec<f64>);

/// [`parse_spec`] for clap.
pub fn parse_values(text: &str) -> Result<Values, String> {
    parse_spec(text).map(Values)
}

/// Parse a SPEC: a number, a comma-separated list of numbers, or `start:stop:step` (inclusive of
/// `stop` when it lies on the grid, to within 1e-9 of a step). Every value must be finite.
pub fn parse_spec(text: &str) -> Result<Vec<f64>, String> {
    let number = |s: &str| -> Result<f64, String> {
        let v: f64 = s.trim().parse().map_err(|_| format!("'{}' is not a number", s.trim()))?;
        if v.is_finite() { Ok(v) } else { Err(format!("'{}' is not finite", s.trim())) }
    };
    let text = text.trim();
    if text.is_empty() {
        return Err("empty value list".to_owned());
    }
    if text.contains(':') {
        let parts: Vec<&str> = text.split(':').collect();
        let [start, stop, step] = parts[..] else {
            return Err(format!("'{text}': a range is start:stop:step"));
        };
        let (start, stop, step) = (number(start)?, number(stop)?, number(step)?);
        if step <= 0.0 {
            return Err(format!("'{text}': the step must be positive"));
        }
        if stop < start {
            return Err(format!("'{text}': stop is below start"));
        }
        let count = ((stop - start) / step + 1e-9).floor();
        if count > 1e7 {
            return Err(format!("'{text}': more than 10 million values"));
        }
        // `count` is a small non-negative integer here.
        Ok((0..=count as u64).map(|k| start + k as f64 * step).collect())
    } else {
        text.split(',').map(number).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::parse_spec;

    #[test]
    fn single_values_lists_and_ranges_parse() {
        assert_eq!(parse_spec("2.5"), Ok(vec![2.5]));
        assert_eq!(parse_spec("0, 1,2"), Ok(vec![0.0, 1.0, 2.0]));
        assert_eq!(parse_spec("0:90:30"), Ok(vec![0.0, 30.0, 60.0, 90.0]));
        assert_eq!(parse_spec("0:1:0.1").map(|v| v.len()), Ok(11));
        assert_eq!(parse_spec("0:10:3"), Ok(vec![0.0, 3.0, 6.0, 9.0]));
    }

    #[test]
    fn empty_malformed_and_endless_specs_are_refused() {
        for bad in ["", "a", "1,,2", "0:10", "0:10:0", "10:0:1", "nan", "0:inf:1", "1:2:3:4"] {
            assert!(parse_spec(bad).is_err(), "{bad}");
        }
    }
}
