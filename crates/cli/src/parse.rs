//! Parsers of command-line values. Each takes the text as typed and says what is wrong with
//! it in words; none panics or allocates beyond the text's size, whatever it is given.

/// Splits `NAME=VALUE` (`--set`, `--input`, `--output`, `--sweep`); the name may not be
/// empty.
pub fn split_assignment<'a>(text: &'a str, flag: &str) -> Result<(&'a str, &'a str), String> {
    text.split_once('=')
        .filter(|(name, _)| !name.is_empty())
        .ok_or_else(|| format!("`{flag} {text}`: expected NAME=VALUE"))
}

/// `WIDTHxHEIGHT`, both from 1 to `u32::MAX` (callers check them against the adapter).
pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let bad = || format!("--size {text}: expected WIDTHxHEIGHT, e.g. 1600x1200");
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(bad());
    }
    Ok((w, h))
}

/// Bits per channel of PNG and TIFF outputs.
pub fn parse_bits(text: &str) -> Result<u8, String> {
    match text {
        "8" => Ok(8),
        "16" => Ok(16),
        _ => Err("PNG and TIFF outputs take 8 or 16 bits".to_string()),
    }
}

/// A number of seconds: 0 (no limit), or from a millisecond to a million seconds.
pub fn parse_seconds(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(s) if s == 0.0 || (1e-3..=1e6).contains(&s) => Ok(s),
        _ => Err("expected 0 (no limit) or a number of seconds from 0.001 to 1000000".to_string()),
    }
}

/// The values of `--sweep NAME=V1,V2,...` or `--vary`: trimmed, none empty, none twice.
pub fn list_values(values: &str) -> Result<Vec<String>, Vec<String>> {
    let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
    let mut problems = Vec::new();
    for (i, value) in values.iter().enumerate() {
        if value.is_empty() {
            problems.push(format!("value {} is empty", i + 1));
        } else if values[..i].contains(value) {
            problems.push(format!("the value `{value}` is given twice"));
        }
    }
    if problems.is_empty() {
        Ok(values)
    } else {
        Err(problems)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_parse_and_refuse_as_documented() {
        assert_eq!(split_assignment("a=b=c", "--set"), Ok(("a", "b=c")));
        assert!(split_assignment("=b", "--set").is_err());
        assert_eq!(parse_size("1600x1200"), Ok((1600, 1200)));
        assert!(parse_size("0x5").is_err() && parse_size("5x99999999999").is_err());
        assert!(parse_seconds("inf").is_err() && parse_seconds("-1").is_err());
        assert_eq!(parse_seconds(" 2.5 "), Ok(2.5));
        assert!(parse_seconds("1e-320").is_err());
        assert_eq!(list_values("1, 2").unwrap(), vec!["1", "2"]);
        assert_eq!(
            list_values("1,,1").unwrap_err(),
            vec!["value 2 is empty", "the value `1` is given twice"]
        );
    }
}
