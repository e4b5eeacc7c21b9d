//! `uru3 chart merge`: the shards of one sweep, each validated row by row as it is read, merged
//! into one folder (table, record and page), refused by name where two shards disagree or the
//! set is incomplete or overlapping.

use super::*;

/// Which table a shard given to `merge` is, and its file: a folder holding one of chart.csv,
/// reach.csv, margin.csv, or such a file (recognised by its header, else by its name).
pub(super) fn shard_table(p: &Path) -> Result<(Kind, PathBuf)> {
    if p.is_dir() {
        let found: Vec<Kind> = Kind::ALL
            .into_iter()
            .filter(|k| p.join(k.file()).exists())
            .collect();
        return match found[..] {
            [k] => Ok((k, p.join(k.file()))),
            [] => Err(InputError(format!(
                "{}: no chart file in this folder (chart.csv, reach.csv or margin.csv)",
                p.display()
            ))
            .into()),
            _ => Err(InputError(format!(
                "{}: this folder holds more than one chart table; give the file",
                p.display()
            ))
            .into()),
        };
    }
    if !p.exists() {
        return Err(InputError(format!("{}: no such chart file", p.display())).into());
    }
    let bytes = table::read_table_file(p)?;
    let first = bytes.split(|&b| b == b'\n').next().unwrap_or_default();
    let first = String::from_utf8_lossy(first);
    let by_header = Kind::ALL
        .into_iter()
        .find(|k| k.header().join(",") == first.trim_end());
    let by_name = Kind::ALL
        .into_iter()
        .find(|k| p.file_name().and_then(|n| n.to_str()) == Some(k.file()));
    // An unknown header is reported by `Table::read` against the chart table's.
    let kind = by_header.or(by_name).unwrap_or(Kind::Chart);
    Ok((kind, p.to_path_buf()))
}

/// `uru3 chart merge --out DIR SHARD...`: join shards' tables (files or folders holding
/// chart.csv, reach.csv or margin.csv, all of one kind) into one table and its charts. Every
/// row is validated; the settings columns must agree across all shards; one point in two
/// shards must have the same values (but for `seconds`). A shard whose run is still writing
/// it (its folder locked) or was interrupted mid-row is refused.
pub(super) fn merge(args: &ChartArgs) -> Result<ExitCode> {
    refuse_flags(
        args,
        "chart merge",
        &[
            ("--xi-x-max", args.xi_x_max.is_some()),
            ("--zeta", args.zeta.is_some()),
            ("--margin", args.margin.is_some()),
            ("--spec", args.spec.is_some()),
            ("--shard", args.shard.is_some()),
            ("--budget", args.budget.is_some()),
            ("--seed", args.seed.is_some()),
        ],
    )?;
    if args.inputs.is_empty() {
        return Err(InputError(
            "chart merge: give the shards' chart.csv, reach.csv or margin.csv files or folders"
                .into(),
        )
        .into());
    }
    let _lock = lock_folder(&args.out)?;
    let out = std::fs::canonicalize(&args.out)?;
    let (kind, first) = merge_shard(&args.inputs[0], &out)?;
    match kind {
        Kind::Chart => merge_into::<ChartRow>(args, &out, first),
        Kind::Reach => merge_into::<ReachRow>(args, &out, first),
        Kind::Margin => merge_into::<MarginRow>(args, &out, first),
    }
}

/// A shard given to merge, checked (not in the `--out` folder `out`, not being written): its
/// table's kind and file.
pub(super) fn merge_shard(p: &Path, out: &Path) -> Result<(Kind, PathBuf)> {
    let folder = shard_folder(p);
    if std::fs::canonicalize(&folder).ok().as_deref() == Some(out) {
        return Err(InputError(format!(
            "chart merge: {} is in the --out folder; merge into another folder",
            p.display()
        ))
        .into());
    }
    let lock = folder.join(LOCK_FILE);
    if locked(&lock) {
        return Err(InputError(format!(
            "{}: a uru3 chart run is still writing this shard ({} is locked); merge after it ends",
            p.display(),
            lock.display()
        ))
        .into());
    }
    shard_table(p)
}

/// Merge the shards of `args` (the first one checked already: its table is `first`) into one
/// `R` table in `args.out` (canonical `out`), and draw its page.
pub(super) fn merge_into<R: Sweep>(
    args: &ChartArgs,
    out: &Path,
    first: PathBuf,
) -> Result<ExitCode> {
    let kind = R::KIND;
    let mut files = vec![first.clone()];
    for p in &args.inputs[1..] {
        let (k, file) = merge_shard(p, out)?;
        if k != kind {
            return Err(InputError(format!(
                "chart merge: {} is a {} table but {} is a {} table",
                file.display(),
                k.file(),
                first.display(),
                kind.file()
            ))
            .into());
        }
        files.push(file);
    }
    // Every shard's record first: the first one sets the spec the rows are checked against,
    // and every other must agree with it.
    let mut reference: Option<(Record, PathBuf)> = None;
    let mut records = Vec::with_capacity(files.len());
    let mut warnings = Vec::new();
    for file in &files {
        let at = file.with_file_name(kind.record_file());
        let rec = Record::read(&at)?;
        match (&rec, &reference) {
            (Some(r), None) => reference = Some((r.clone(), at.clone())),
            (Some(r), Some((first, first_at))) => {
                if let Some((key, a, b)) = first.spec_difference(r) {
                    return Err(InputError(format!(
                        "{}: spec.{key}: this shard was computed with {key} = {b}, {} with {a} (mixing them would chart two specs as one)",
                        at.display(),
                        first_at.display()
                    ))
                    .into());
                }
                if r.sweep_points != first.sweep_points
                    || r.shard.map(|s| s[1]) != first.shard.map(|s| s[1])
                {
                    return Err(InputError(format!(
                        "{}: shard: this shard is of a sweep of {} points in {} shards, {} of one of {} points in {} (shards of two sweeps)",
                        at.display(),
                        r.sweep_points,
                        r.shard.map_or(1, |s| s[1]),
                        first_at.display(),
                        first.sweep_points,
                        first.shard.map_or(1, |s| s[1])
                    ))
                    .into());
                }
            }
            (None, _) => warnings.push(format!(
                "warning: {}: no record of the spec its rows were computed with ({} is missing: a table of an older uru3); merged without a check of its spec or its shard",
                file.display(),
                at.display()
            )),
        }
        records.push(rec);
    }
    let mut table = Table::<R>::new(None, None, None);
    if let Some((r, at)) = &reference {
        table.spec = Some(r.rules(at)?);
    }
    let mut read = Vec::with_capacity(files.len());
    for file in &files {
        read.push(table.read(file, TornTail::Refuse)?.rows);
    }
    if let Some((r, _)) = &reference {
        check_shard_set(&files, &records, &read, r)?;
    }
    // Said once every shard is known to be valid, so that a refusal stays one line.
    for w in warnings {
        eprintln!("{w}");
    }
    prepare_outputs(&args.out, kind)?;
    let path = args.out.join(kind.file());
    let record_path = args.out.join(kind.record_file());
    match &reference {
        Some((r, _)) => Record {
            shard: None,
            ..r.clone()
        }
        .write(&record_path)?,
        // No shard says what decided its rows: neither may the merged table.
        None => match std::fs::remove_file(&record_path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(
                    InputError(format!("{}: cannot remove: {e}", record_path.display())).into(),
                )
            }
            _ => {}
        },
    }
    write_table(&path, &table.rows)?;
    R::write_page(&args.out, &table.rows)?;
    outln!("merged {} points into {}", table.rows.len(), path.display())?;
    Ok(ExitCode::SUCCESS)
}

/// The shards given to a merge (`files`, their `records`, the rows `read` from each) make the
/// whole sweep of `reference`: every shard `K/N` is there, and each holds all of its points.
pub(super) fn check_shard_set(
    files: &[PathBuf],
    records: &[Option<Record>],
    read: &[usize],
    reference: &Record,
) -> Result<(), InputError> {
    let n = reference.shard.map_or(1, |s| s[1]);
    let total = reference.sweep_points;
    let given: BTreeSet<usize> = records
        .iter()
        .flatten()
        .map(|r| r.shard.map_or(0, |s| s[0]))
        .collect();
    let missing: Vec<String> = (0..n)
        .filter(|k| !given.contains(k))
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() && records.iter().all(Option::is_some) {
        return Err(InputError(format!(
            "chart merge: the sweep has {n} shards and shard{} {} {} missing; give every shard's folder",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
            if missing.len() == 1 { "is" } else { "are" }
        )));
    }
    for ((file, rec), &rows) in files.iter().zip(records).zip(read) {
        let Some(rec) = rec else { continue };
        let k = rec.shard.map_or(0, |s| s[0]);
        let want = record::shard_points(k, n, total);
        if rows < want {
            return Err(InputError(format!(
                "{}: shard {k}/{n} holds {rows} of its {want} points (its run did not finish; resume it, then merge)",
                file.display()
            )));
        }
    }
    Ok(())
}
