//! The shards of a sharded study (a scan, a network search), as a merge
//! checks them: one study's, each once, none missing.

use std::path::Path;

use super::scan::Shard;

/// One shard as a merge reads it: its directory, which shard it is and
/// what identifies its study (equal for every shard of one).
pub(crate) struct ShardOf<'a> {
    pub dir: &'a Path,
    pub shard: Shard,
    pub identity: &'a str,
}

/// Checks that `shards` are the shards of one study (`what`: "scan",
/// "search"): the first one's identity and split, each shard once, none
/// missing. Returns their positions in shard order.
pub(crate) fn check_shard_set(shards: &[ShardOf], what: &str) -> Result<Vec<usize>, String> {
    let Some(first) = shards.first() else {
        return Err("no shard directories given".into());
    };
    if let Some(s) = shards.iter().find(|s| s.identity != first.identity) {
        return Err(format!(
            "{} belongs to another {what} than {} (its fingerprint {} ≠ {})",
            s.dir.display(),
            first.dir.display(),
            s.identity,
            first.identity
        ));
    }
    let n = first.shard.count;
    if let Some(s) = shards.iter().find(|s| s.shard.count != n) {
        return Err(format!(
            "{} is shard {}/{} of a split into {} parts, {} is of a split into {n}",
            s.dir.display(),
            s.shard.index,
            s.shard.count,
            s.shard.count,
            first.dir.display()
        ));
    }
    let mut order: Vec<usize> = (0..shards.len()).collect();
    order.sort_by_key(|&k| shards[k].shard.index);
    for w in order.windows(2) {
        let (a, b) = (&shards[w[0]], &shards[w[1]]);
        if a.shard.index == b.shard.index {
            return Err(format!(
                "shard {}/{n} is given twice ({} and {})",
                a.shard.index,
                a.dir.display(),
                b.dir.display()
            ));
        }
    }
    let missing: Vec<String> = (1..=n)
        .filter(|i| !order.iter().any(|&k| shards[k].shard.index == *i))
        .map(|i| format!("{i}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(format!("missing shard(s) {}", missing.join(", ")));
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shard(index: u64, count: u64) -> Shard {
        Shard { index, count }
    }

    #[test]
    fn a_set_is_one_studys_shards_each_once_none_missing() {
        let (a, b, c) = (Path::new("a"), Path::new("b"), Path::new("c"));
        let of = |dir, index, count, identity| ShardOf {
            dir,
            shard: shard(index, count),
            identity,
        };
        let order = check_shard_set(
            &[of(a, 2, 3, "x"), of(b, 3, 3, "x"), of(c, 1, 3, "x")],
            "scan",
        );
        assert_eq!(order.unwrap(), vec![2, 0, 1]);
        let err = |set: &[ShardOf]| check_shard_set(set, "scan").unwrap_err();
        assert!(err(&[of(a, 1, 2, "x"), of(b, 2, 2, "y")]).contains("b belongs to another scan"));
        assert!(err(&[of(a, 1, 2, "x"), of(b, 2, 3, "x")]).contains("of a split into 3 parts"));
        assert!(err(&[of(a, 1, 2, "x"), of(b, 1, 2, "x")])
            .contains("shard 1/2 is given twice (a and b)"));
        assert_eq!(
            err(&[of(a, 1, 3, "x"), of(b, 3, 3, "x")]),
            "missing shard(s) 2/3"
        );
        assert_eq!(err(&[]), "no shard directories given");
    }
}
