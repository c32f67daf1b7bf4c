//! Shards: the contiguous run ranges a `--shard K/N` owns, and the chunks of a directory.

use crate::campaign::spec::Campaign;
use std::ops::Range;

/// The K-th (1-based) of N shards: the contiguous runs of [`Shard::runs`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// Parses "K/N".
    pub fn parse(s: &str) -> Result<Shard, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s}: expected K/N, e.g. 2/8"))?;
        let k: u64 = k
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s}: K is not a positive integer"))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s}: N is not a positive integer"))?;
        if n == 0 || k == 0 || k > n {
            return Err(format!("--shard {s}: expected 1 <= K <= N"));
        }
        Ok(Shard { index: k, count: n })
    }

    /// The runs of this shard among `total`: `floor(total (K-1)/N) .. floor(total K/N)`
    /// (in u128, so no product overflows). Consecutive shards meet end to start, shard N
    /// ends at `total`, and their sizes are `floor(total/N)` or one more.
    pub fn runs(&self, total: u64) -> Range<u64> {
        let at = |k: u64| (total as u128 * k as u128 / self.count as u128) as u64;
        at(self.index - 1)..at(self.index)
    }
}

/// The chunks a directory of campaign `c` runs: those of its shard's runs, or of all.
pub(super) fn layout(c: &Campaign, shard: Option<Shard>) -> Chunks {
    let all = 0..c.total_runs();
    Chunks::new(shard.map_or(all, |s| s.runs(c.total_runs())), c.chunk_size)
}

/// The chunks of the runs `runs`: consecutive ranges of `size` runs from its start, the
/// last one shorter. Computed, never listed: a campaign of 10^9 runs in small chunks
/// holds no per-chunk state before its first run (the bookkeeping grows with the chunks
/// finished, [`super::chunks::Done`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Chunks {
    runs: Range<u64>,
    size: u64,
}

impl Chunks {
    pub(super) fn new(runs: Range<u64>, size: u64) -> Self {
        Self {
            runs,
            size: size.max(1),
        }
    }

    /// The number of chunks.
    pub(super) fn len(&self) -> u64 {
        (self.runs.end.saturating_sub(self.runs.start)).div_ceil(self.size)
    }

    /// The runs of all the chunks.
    pub(super) fn runs(&self) -> Range<u64> {
        self.runs.clone()
    }

    /// The `k`-th chunk (`k < len()`).
    pub(super) fn get(&self, k: u64) -> Range<u64> {
        let s = self.runs.start + k * self.size;
        s..(s + self.size).min(self.runs.end)
    }

    /// The chunk holding run `run` (a run of [`Chunks::runs`]).
    pub(super) fn of_run(&self, run: u64) -> Range<u64> {
        self.get((run - self.runs.start) / self.size)
    }

    pub(super) fn iter(&self) -> impl Iterator<Item = Range<u64>> + '_ {
        (0..self.len()).map(|k| self.get(k))
    }

    /// Whether `ch` is one of the chunks.
    pub(super) fn contains(&self, ch: &Range<u64>) -> bool {
        ch.start >= self.runs.start
            && ch.start < self.runs.end
            && (ch.start - self.runs.start).is_multiple_of(self.size)
            && *ch == self.of_run(ch.start)
    }

    /// The first `k` chunks.
    pub(super) fn first(&self, k: u64) -> Chunks {
        let end = if k >= self.len() {
            self.runs.end
        } else {
            self.get(k).start
        };
        Chunks::new(self.runs.start..end, self.size)
    }

    /// The chunks not in `done` (a list of chunks of these, in run order), as the
    /// stretches between them: one stretch more than `done` holds at most.
    pub(super) fn without<'a>(&self, done: impl Iterator<Item = Range<u64>> + 'a) -> Vec<Chunks> {
        let mut out = Vec::new();
        let mut at = self.runs.start;
        for ch in done.filter(|ch| self.contains(ch)) {
            if ch.start > at {
                out.push(Chunks::new(at..ch.start, self.size));
            }
            at = at.max(ch.end);
        }
        if at < self.runs.end {
            out.push(Chunks::new(at..self.runs.end, self.size));
        }
        out
    }
}

/// "runs 16-23 are" / "run 7 is".
pub(super) fn show_runs_verb(r: &Range<u64>) -> String {
    format!(
        "{} {}",
        show_runs(r),
        if r.end - r.start == 1 { "is" } else { "are" }
    )
}

/// "runs 16-23" (inclusive, for people) of a non-empty half-open range.
pub(super) fn show_runs(r: &Range<u64>) -> String {
    if r.end - r.start == 1 {
        format!("run {}", r.start)
    } else {
        format!("runs {}-{}", r.start, r.end - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::tables;
    use std::path::Path;

    #[test]
    fn shards_are_disjoint_complete_and_balanced_to_one_run() {
        // Every total up to 130 and every N up to total + 6 (N > total included), and a few
        // totals near u64::MAX where total * K overflows u64.
        let big = [u64::MAX, u64::MAX - 1, 1 << 63, 10_000_000_007];
        for total in (0..=130u64).chain(big) {
            let ns: Vec<u64> = if total > 130 {
                vec![1, 2, 3, 7, 1000, u64::MAX]
            } else {
                (1..=total + 6).collect()
            };
            for n in ns {
                let parts: Vec<Range<u64>> = if n > 10_000 {
                    [1, 2, n / 2, n - 1, n]
                        .iter()
                        .map(|k| {
                            Shard {
                                index: *k,
                                count: n,
                            }
                            .runs(total)
                        })
                        .collect()
                } else {
                    (1..=n)
                        .map(|k| Shard { index: k, count: n }.runs(total))
                        .collect()
                };
                // Disjoint and complete: shard 1 starts at 0, each starts where the
                // previous ended, the last ends at `total` (checked when every shard is
                // listed).
                if n <= 10_000 {
                    assert_eq!(parts[0].start, 0);
                    assert_eq!(parts.last().unwrap().end, total, "total {total}, N {n}");
                    for w in parts.windows(2) {
                        assert_eq!(w[0].end, w[1].start, "total {total}, N {n}: {parts:?}");
                    }
                }
                // Balanced to within one run: every size is floor(total/N) or one more.
                for p in &parts {
                    let len = p.end - p.start;
                    assert!(
                        len == total / n || len == total / n + 1,
                        "total {total}, N {n}: {p:?}"
                    );
                }
                // More shards than runs: exactly N - total empty shards.
                if n > total && n <= 10_000 {
                    assert_eq!(
                        parts.iter().filter(|p| p.is_empty()).count() as u64,
                        n - total
                    );
                }
            }
        }
    }

    #[test]
    fn a_shards_chunks_tile_its_runs() {
        let text = r#"{"name": "t", "seed": 1, "runs_per_point": 23, "chunk_size": 4,
            "grid": [{"field": "initial.rate_deg_s", "values": [5, 10, 15]}]}"#;
        let c = Campaign::from_json_str(text, Path::new("."), "t", None).unwrap();
        assert_eq!(c.total_runs(), 69);
        // Unsharded: 17 chunks of 4 and a last one of 1.
        let all = layout(&c, None);
        assert_eq!(all.len(), 18);
        assert_eq!((all.get(0), all.get(17)), (0..4, 68..69));
        assert!(all.contains(&(64..68)) && all.contains(&(68..69)));
        assert!(!all.contains(&(65..69)) && !all.contains(&(68..70)) && !all.contains(&(0..3)));
        assert_eq!(all.of_run(66), 64..68);
        assert_eq!(all.first(2).iter().collect::<Vec<_>>(), vec![0..4, 4..8]);
        // Without chunks 1 and 2 and the last: the stretches 0..4 and 12..68.
        let rest = all.without([4..8, 8..12, 68..69].into_iter());
        assert_eq!(rest, vec![Chunks::new(0..4, 4), Chunks::new(12..68, 4)]);
        assert_eq!(all.iter().collect::<Vec<_>>(), c.chunks_of(0..69));
        for n in [1, 2, 5, 69, 70, 100] {
            let mut at = 0;
            for k in 1..=n {
                let s = Shard { index: k, count: n };
                let r = s.runs(69);
                let chunks = layout(&c, Some(s));
                assert_eq!(chunks.len(), (r.end - r.start).div_ceil(4), "N {n} K {k}");
                for ch in chunks.iter() {
                    assert_eq!(ch.start, at, "N {n} K {k}: {chunks:?}");
                    assert!(ch.end > ch.start && ch.end - ch.start <= 4);
                    at = ch.end;
                }
                assert_eq!(at, r.end);
            }
            assert_eq!(at, 69);
        }
    }

    #[test]
    fn chunk_files_are_named_by_their_runs() {
        assert_eq!(
            tables::chunk_path(Path::new("o"), &(16..24)),
            Path::new("o/chunks/chunk-000000016-000000023.parquet")
        );
        assert_eq!(show_runs(&(16..24)), "runs 16-23");
        assert_eq!(show_runs_verb(&(7..8)), "run 7 is");
    }

    #[test]
    fn shard_parse() {
        assert_eq!(Shard::parse("2/8"), Ok(Shard { index: 2, count: 8 }));
        assert_eq!(Shard::parse(" 8 / 8 "), Ok(Shard { index: 8, count: 8 }));
        for bad in ["0/4", "5/4", "1/0", "x/2", "2", "1/-3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }
}
