//! The one "did you mean" helper of the crate, used by the scenario (unknown keys,
//! `--set` paths) and by the campaign file (keys, distribution names, scenario fields,
//! grid axes). One place so that every misspelling gets the same kind of answer.

/// The candidate closest to `word`: the smallest Levenshtein distance, at most 3 and at
/// most half the longer word's length (so that short words do not match anything).
pub fn closest<'a, S: AsRef<str> + 'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a S>,
) -> Option<String> {
    candidates
        .into_iter()
        .map(|c| (strsim::levenshtein(word, c.as_ref()), c.as_ref()))
        .filter(|(d, c)| *d <= 3 && *d * 2 <= c.len().max(word.len()))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c.to_string())
}

/// [`closest`], else the only candidate that starts with `word` (at least 3 characters:
/// a unit suffix left out, `final_rate` -> `final_rate_deg_s`).
pub fn suggest<'a, S: AsRef<str> + 'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a S> + Clone,
) -> Option<String> {
    closest(word, candidates.clone()).or_else(|| {
        let starts: Vec<&str> = candidates
            .into_iter()
            .map(AsRef::as_ref)
            .filter(|c| word.len() >= 3 && c.starts_with(word))
            .collect();
        (starts.len() == 1).then(|| starts[0].to_string())
    })
}

/// The hint after an unknown key: " (did you mean `x`?)", or the list of known keys.
pub fn key_hint<'a, S: AsRef<str> + 'a>(
    key: &str,
    known: impl IntoIterator<Item = &'a S> + Clone,
) -> String {
    match suggest(key, known.clone()) {
        Some(s) => format!(" (did you mean `{s}`?)"),
        None => {
            let all: Vec<&str> = known.into_iter().map(AsRef::as_ref).collect();
            format!(" (expected one of: {})", all.join(", "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_and_prefix() {
        let keys = ["runs_per_point", "seed", "final_rate_deg_s"];
        assert_eq!(
            closest("runs_per_pont", &keys).as_deref(),
            Some("runs_per_point")
        );
        // Too far for an edit, but the only key with this prefix.
        assert_eq!(closest("final_rate", &keys), None);
        assert_eq!(
            suggest("final_rate", &keys).as_deref(),
            Some("final_rate_deg_s")
        );
        // Short words match nothing by prefix or by a large relative edit.
        assert_eq!(suggest("s", &keys), None);
        assert_eq!(
            key_hint("zzz", &["a", "b"]),
            " (expected one of: a, b)".to_string()
        );
    }
}
