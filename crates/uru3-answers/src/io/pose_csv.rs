//! Reading a pose CSV (header `xi_z,xi_x,phi`, any column order, other columns ignored) in
//! blocks parsed in parallel, handed on in file order, in bounded memory: the input side of
//! `uru3 eval --poses` and `uru3 bench`.
//!
//! How, and why this way:
//!
//! - **Blocks.** One thread reads the file in blocks of about `block_bytes` and cuts each one
//!   right after the terminator (`\r` or `\n`) that ends a record, where a reader of the whole
//!   file stands between two records. In a block without a quote character that is the last
//!   terminator that follows record content, found from the end. A block that contains a `"`
//!   may hold a quoted field with a line break in it, so it is cut instead after the last
//!   record that the csv crate's own state machine (`csv-core`, the reader's settings)
//!   completes: quoted fields are never split, and files with quotes keep the parallel path. A
//!   record longer than a block makes that block grow.
//! - **Parsing.** Each block is parsed on the rayon pool by the csv crate's reader itself, fed
//!   first a record of as many empty fields as the header has and then the block. So the reader
//!   checks every record against the header's field count (`row has N fields, the header has
//!   M`), checks UTF-8, skips blank lines and CRLF endings, and never strips a UTF-8 BOM inside
//!   the file, exactly as one reader over the whole file does; its positions are that reader's
//!   once shifted by where the block starts.
//! - **Order and errors.** Results are taken in file order and the first block with bad input
//!   ends the run with its first bad record, so the first bad line of the file is the one
//!   reported even though later blocks were parsed at the same time; the blocks before it have
//!   been handed on, the ones after it are dropped. The message names the file, the line and
//!   the field. A row is bad input when a pose field is not a finite number or the pose lies
//!   outside the one admissible range of a pose, [`uru3::model::pose::POSE_LIMITS`] (as
//!   `--pose`). Line and record numbers depend on all earlier blocks, so on that path the block
//!   is parsed once more knowing where it starts.
//! - **Line numbers** are those of the line on which the bad record starts. (The csv crate's
//!   record position is where the reader stood before the record, ahead of the blank lines and
//!   of the `\n` of a CRLF ending that it skips first; the reader this module replaced reported
//!   that line, one or more too early in those files.)
//! - **Memory.** At most [`blocks_in_flight`] blocks (input, poses and output) are alive at
//!   once, and a block outgrows `block_bytes` only by one record of at most
//!   [`MAX_RECORD_BYTES`]; a longer record (or header) is bad input, named by its line once
//!   that many bytes have been read (else `/dev/zero` or one 50 MB line would grow memory
//!   and rescan the growing block for minutes).

use crate::io::input::{
    admissible_pose, csv_problem, header_error, is_too_long, parse_number, record_too_long,
    InputError, RecordTooLong, MAX_RECORD_BYTES,
};
use anyhow::{anyhow, Result};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::Read;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use uru3::eval::kernel::Poses;
use uru3::model::pose::Pose;

/// Block size of `uru3 eval --poses` and `uru3 bench`: about 2,400 rows of a typical pose file
/// (28 bytes a row), 2 ms of parsing, evaluating and formatting on one core, 0.5 MB of output
/// rows. Larger blocks gain nothing measurable and cost memory: with [`blocks_in_flight`]
/// blocks alive, `uru3 eval --poses` peaks at about 9 MB with these, 14–20 MB with 256 KiB
/// blocks and 35–60 MB with 1 MiB ones (2 threads).
pub const BLOCK_BYTES: usize = 1 << 16;

/// The pose columns, in the order of [`PoseBlock`]'s fields.
const NAMES: [&str; 3] = ["xi_z", "xi_x", "phi"];

/// How many blocks may be read and not yet handed on: enough to keep every thread of the rayon
/// pool busy while one block waits for an earlier one, few enough to bound memory.
pub fn blocks_in_flight() -> usize {
    2 * rayon::current_num_threads() + 1
}

/// The poses of one block in file order, structure-of-arrays (rad).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PoseBlock {
    /// Tilt directions.
    pub xi_z: Vec<f64>,
    /// Inclinations.
    pub xi_x: Vec<f64>,
    /// Redundant angles.
    pub phi: Vec<f64>,
}

impl PoseBlock {
    fn with_capacity(n: usize) -> Self {
        Self {
            xi_z: Vec::with_capacity(n),
            xi_x: Vec::with_capacity(n),
            phi: Vec::with_capacity(n),
        }
    }

    /// Number of poses.
    pub fn len(&self) -> usize {
        self.xi_z.len()
    }

    /// No poses.
    pub fn is_empty(&self) -> bool {
        self.xi_z.is_empty()
    }

    /// The poses as the kernel takes them.
    pub fn poses(&self) -> Poses<'_> {
        Poses {
            xi_z: &self.xi_z,
            xi_x: &self.xi_x,
            phi: &self.phi,
        }
    }
}

/// A pose CSV whose header has been read and checked.
pub struct PoseCsv {
    layout: Layout,
    file: File,
    /// The bytes after the header that were read with it.
    ahead: Vec<u8>,
    /// The whole-file reader's position after the header, where the first block starts.
    start: csv::Position,
}

/// What the parser of every block needs to know of the file.
struct Layout {
    /// The file name as shown in messages.
    shown: String,
    /// Column of `xi_z`, `xi_x`, `phi`.
    columns: [usize; 3],
    /// The first record of every block buffer: as many empty fields as the header has (at
    /// least three, so it is never a blank line, which the reader would skip).
    prefix: Vec<u8>,
}

/// The file as the header's reader reads it, keeping what it read.
struct Recorder {
    file: File,
    seen: Vec<u8>,
}

impl Read for Recorder {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        // The header, plus what the csv reader reads ahead of it, is one record.
        if self.seen.len() > MAX_RECORD_BYTES + (1 << 16) {
            return Err(std::io::Error::other(RecordTooLong));
        }
        let n = self.file.read(buf)?;
        self.seen.extend_from_slice(&buf[..n]);
        Ok(n)
    }
}

fn is_terminator(b: u8) -> bool {
    b == b'\n' || b == b'\r'
}

/// The line breaks at the start of `data` that the csv crate's reader skips before a record
/// (blank lines, the `\n` of CRLF endings): where a record's position points there, the record
/// itself starts this many lines after the position's line.
pub(crate) fn skipped_line_breaks(data: &[u8]) -> u64 {
    data.iter()
        .take_while(|&&b| is_terminator(b))
        .filter(|&&b| b == b'\n')
        .count() as u64
}

impl PoseCsv {
    /// Open the file and check its header (status-2 errors name the file and line 1).
    pub fn open(path: &Path) -> Result<Self, InputError> {
        let shown = path.display().to_string();
        let file = File::open(path)
            .map_err(|e| InputError(format!("{shown}: cannot read the pose file: {e}")))?;
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(Recorder {
                file,
                seen: Vec::new(),
            });
        let header = reader
            .headers()
            .map_err(|e| header_error(&shown, &e))?
            .clone();
        let mut columns = [0usize; 3];
        for (c, name) in NAMES.iter().enumerate() {
            columns[c] = header.iter().position(|h| h == *name).ok_or_else(|| {
                InputError(format!(
                    "{shown}:1: header: column '{name}' is missing (expected xi_z,xi_x,phi, got '{}')",
                    uru3::io::toml_text::excerpt(&header.iter().collect::<Vec<_>>().join(","), 200)
                ))
            })?;
        }
        let mut prefix = vec![b','; header.len() - 1];
        prefix.push(b'\n');
        let start = reader.position().clone();
        // The csv reader has read ahead of the header: those bytes start the first block (no
        // seeking, so pipes such as /dev/stdin work).
        let Recorder { file, seen } = reader.into_inner();
        let ahead = usize::try_from(start.byte())
            .ok()
            .and_then(|b| seen.get(b..))
            .unwrap_or_default()
            .to_vec();
        Ok(Self {
            layout: Layout {
                shown,
                columns,
                prefix,
            },
            file,
            ahead,
            start,
        })
    }

    /// Read the poses in blocks of about `block_bytes`, run `work` on each block on the rayon
    /// pool, and give the results to `emit` in file order. Bad input stops the run with the
    /// first bad record of the file, after `emit` has had every block before it. The calling
    /// thread reads, waits and emits, so it should not be one of the pool's own threads.
    pub fn for_each_block<T, W, E>(self, block_bytes: usize, work: W, mut emit: E) -> Result<()>
    where
        T: Send,
        W: Fn(PoseBlock) -> Result<T> + Sync,
        E: FnMut(T) -> Result<()>,
    {
        let Self {
            layout,
            file,
            ahead,
            start,
        } = self;
        let mut blocks = Blocks {
            file,
            block_bytes: block_bytes.max(1),
            prefix: &layout.prefix,
            carry: ahead,
            eof: false,
        };
        let window = blocks_in_flight();
        let stop = AtomicBool::new(false);
        let (layout, work, stop) = (&layout, &work, &stop);
        rayon::in_place_scope(|s| {
            let (tx, rx) = mpsc::channel::<(usize, Outcome<T>)>();
            let mut pending = BTreeMap::new();
            // Blocks read, blocks handed on, and the whole-file reader's position where the
            // next block to hand on starts.
            let (mut read, mut done, mut eof) = (0usize, 0usize, false);
            let mut at = start;
            let result = 'run: loop {
                while !eof && read - done < window {
                    match blocks.next_block() {
                        Ok(Some(block)) => {
                            let tx = tx.clone();
                            let id = read;
                            s.spawn(move |_| {
                                let outcome = if stop.load(Ordering::Relaxed) {
                                    Outcome::Skipped
                                } else {
                                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                                        run_block(layout, block, work)
                                    }))
                                    .unwrap_or_else(Outcome::Panicked)
                                };
                                // The receiver is gone only when the run has ended already.
                                let _ = tx.send((id, outcome));
                            });
                        }
                        Ok(None) => {
                            eof = true;
                            break;
                        }
                        Err(e) if is_too_long(&e) => {
                            pending.insert(read, Outcome::TooLong(blocks.take_carry()));
                            eof = true;
                        }
                        Err(e) => {
                            let msg = format!("{}: cannot read the pose file: {e}", layout.shown);
                            pending.insert(read, Outcome::Unreadable(InputError(msg)));
                            eof = true;
                        }
                    }
                    read += 1;
                }
                if done == read {
                    break Ok(());
                }
                while !pending.contains_key(&done) {
                    match rx.recv() {
                        Ok((id, outcome)) => {
                            pending.insert(id, outcome);
                        }
                        Err(_) => break 'run Err(anyhow!("the pose file's block workers stopped")),
                    }
                }
                while let Some(outcome) = pending.remove(&done) {
                    done += 1;
                    match outcome {
                        Outcome::Done {
                            value,
                            bytes,
                            lines,
                            records,
                        } => {
                            let (byte, line, record) = (at.byte(), at.line(), at.record());
                            at.set_byte(byte + bytes)
                                .set_line(line + lines)
                                .set_record(record + records);
                            if let Err(e) = emit(value) {
                                break 'run Err(e);
                            }
                        }
                        Outcome::BadInput(block) => {
                            break 'run Err(match layout.parse(&block, &at) {
                                Err(e) => e.into(),
                                Ok(_) => anyhow!(
                                    "{}: a block of the pose file parsed differently twice",
                                    layout.shown
                                ),
                            });
                        }
                        Outcome::Unreadable(e) => break 'run Err(e.into()),
                        Outcome::TooLong(head) => {
                            // The record starts after the blank lines and CRLF ends at the
                            // block's start.
                            let line = at.line() + skipped_line_breaks(&head);
                            break 'run Err(record_too_long(&layout.shown, line).into());
                        }
                        Outcome::Failed(e) => break 'run Err(e),
                        Outcome::Panicked(payload) => {
                            stop.store(true, Ordering::Relaxed);
                            std::panic::resume_unwind(payload)
                        }
                        Outcome::Skipped => {
                            break 'run Err(anyhow!("a block of the pose file was skipped"))
                        }
                    }
                }
            };
            // Blocks still queued need not be parsed any more.
            stop.store(true, Ordering::Relaxed);
            result
        })
    }
}

/// The layout's prefix followed by one block of the file.
struct Block {
    buf: Vec<u8>,
}

/// What became of one block.
enum Outcome<T> {
    /// Parsed and worked on: the value, and the bytes, line breaks and records of the block.
    Done {
        value: T,
        bytes: u64,
        lines: u64,
        records: u64,
    },
    /// Bad input somewhere in the block; parsed again for the message once its start is known.
    BadInput(Block),
    /// Reading the file failed here.
    Unreadable(InputError),
    /// A record longer than [`MAX_RECORD_BYTES`] starts this block; the block's first bytes.
    TooLong(Vec<u8>),
    /// `work` failed.
    Failed(anyhow::Error),
    /// `work` panicked (a bug); the panic goes on in the calling thread.
    Panicked(Box<dyn std::any::Any + Send>),
    /// Not worked on because the run had ended.
    Skipped,
}

fn run_block<T>(
    layout: &Layout,
    block: Block,
    work: &(impl Fn(PoseBlock) -> Result<T> + Sync),
) -> Outcome<T> {
    // Where the block starts is known only once the blocks before it are done; positions
    // matter only for messages, and on that path the block is parsed again.
    let unknown = csv::Position::new();
    match layout.parse(&block, &unknown) {
        Ok((poses, end)) => {
            let bytes = (block.buf.len() - layout.prefix.len()) as u64;
            drop(block);
            match work(poses) {
                Ok(value) => Outcome::Done {
                    value,
                    bytes,
                    lines: end.line() - 1,
                    records: end.record(),
                },
                Err(e) => Outcome::Failed(e),
            }
        }
        Err(_) => Outcome::BadInput(block),
    }
}

impl Layout {
    /// Parse one block, which starts where a whole-file reader stands at `start` (for the
    /// messages): its poses and the position at its end as if it started at byte 0, line 1,
    /// record 0.
    fn parse(
        &self,
        block: &Block,
        start: &csv::Position,
    ) -> Result<(PoseBlock, csv::Position), InputError> {
        // No trimming here: `parse_number` trims each pose field, and the other columns are
        // not looked at, so the result is that of the header's `Trim::All`.
        let mut reader = csv::ReaderBuilder::new().from_reader(&block.buf[..]);
        let data = &block.buf[self.prefix.len()..];
        // Read the prefix first, so that the position of the first record is after it.
        reader
            .byte_headers()
            .map_err(|e| self.csv_error(data, start, &e))?;
        let mut poses = PoseBlock::with_capacity(data.len() / 24);
        let mut record = csv::StringRecord::new();
        loop {
            match reader.read_record(&mut record) {
                Ok(false) => break,
                Ok(true) => {
                    let line = || self.line(data, start, record.position());
                    let mut v = [0.0; 3];
                    for (i, value) in v.iter_mut().enumerate() {
                        let what = || format!("{}:{}: {}", self.shown, line(), NAMES[i]);
                        let field = record.get(self.columns[i]).ok_or_else(|| {
                            InputError(format!("{}: the field is missing", what()))
                        })?;
                        *value = parse_number(field, &what)?;
                    }
                    // The one admissible range of a pose, as `--pose`: a row of
                    // degrees typed for radians is refused like a row of text.
                    let place = || format!("{}:{}", self.shown, line());
                    admissible_pose(Pose::new(v[0], v[1], v[2]), &place)?;
                    poses.xi_z.push(v[0]);
                    poses.xi_x.push(v[1]);
                    poses.phi.push(v[2]);
                }
                Err(e) => return Err(self.csv_error(data, start, &e)),
            }
        }
        Ok((poses, self.shift(&csv::Position::new(), reader.position())))
    }

    /// A position of the block's reader as the whole-file reader's, for a block at `start`.
    fn shift(&self, start: &csv::Position, pos: &csv::Position) -> csv::Position {
        // The prefix is one record and one line break long.
        let mut p = csv::Position::new();
        p.set_byte(start.byte() + pos.byte().saturating_sub(self.prefix.len() as u64))
            .set_line((start.line() + pos.line()).saturating_sub(2).max(1))
            .set_record((start.record() + pos.record()).saturating_sub(1));
        p
    }

    /// The line on which the record at `pos` starts: the reader's line there plus the line
    /// breaks of the blank lines and CRLF endings it skips first.
    fn line(&self, data: &[u8], start: &csv::Position, pos: Option<&csv::Position>) -> String {
        let Some(pos) = pos else {
            return "?".into();
        };
        let at =
            usize::try_from(pos.byte()).map_or(data.len(), |b| b.saturating_sub(self.prefix.len()));
        let skipped = skipped_line_breaks(data.get(at..).unwrap_or_default());
        (self.shift(start, pos).line() + skipped).to_string()
    }

    fn csv_error(&self, data: &[u8], start: &csv::Position, e: &csv::Error) -> InputError {
        let line = self.line(data, start, e.position());
        let msg = match e.kind() {
            // The csv crate's own message, with the whole-file reader's numbers.
            csv::ErrorKind::Utf8 {
                pos: Some(pos),
                err,
            } => {
                let p = self.shift(start, pos);
                format!(
                    "CSV parse error: record {} (line {}, field: {}, byte: {}): {err}",
                    p.record(),
                    p.line(),
                    err.field(),
                    p.byte()
                )
            }
            _ => csv_problem(e),
        };
        InputError(format!("{}:{line}: {msg}", self.shown))
    }
}

/// The reader of blocks (one thread).
struct Blocks<'a> {
    file: File,
    block_bytes: usize,
    prefix: &'a [u8],
    /// Bytes read after the last cut: the start of the next block.
    carry: Vec<u8>,
    eof: bool,
}

impl Blocks<'_> {
    /// The bytes kept after the last cut (after a [`RecordTooLong`], the record's start).
    fn take_carry(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.carry)
    }

    /// The next block, `None` at the end of the file.
    fn next_block(&mut self) -> std::io::Result<Option<Block>> {
        let p = self.prefix.len();
        let mut buf = Vec::with_capacity(p + self.carry.len() + self.block_bytes);
        buf.extend_from_slice(self.prefix);
        buf.append(&mut self.carry);
        loop {
            if !self.eof {
                let n = (&mut self.file)
                    .take(self.block_bytes as u64)
                    .read_to_end(&mut buf)?;
                self.eof = n == 0;
            }
            let cut = if self.eof {
                if buf.len() == p {
                    return Ok(None);
                }
                buf.len() - p
            } else {
                match cut_point(&buf[p..]) {
                    Some(c) => c,
                    None if buf.len() - p > MAX_RECORD_BYTES => {
                        // No record ends in this many bytes: keep the start for the message.
                        buf.truncate(p + 4096);
                        self.carry = buf.split_off(p);
                        return Err(std::io::Error::other(RecordTooLong));
                    }
                    None => continue,
                }
            };
            self.carry = buf[p + cut..].to_vec();
            buf.truncate(p + cut);
            return Ok(Some(Block { buf }));
        }
    }
}

/// Where to cut `data`, which starts where a whole-file reader stands between two records:
/// right after the terminator that ends its last complete record; `None` if no record ends.
pub(crate) fn cut_point(data: &[u8]) -> Option<usize> {
    if !data.contains(&b'"') {
        // Without quotes a terminator ends a record exactly when record content precedes it;
        // the others are blank lines and the `\n` of CRLF endings.
        return (1..data.len())
            .rev()
            .find(|&i| is_terminator(data[i]) && !is_terminator(data[i - 1]))
            .map(|i| i + 1);
    }
    let mut core = csv_core::Reader::new();
    let (mut out, mut ends) = ([0u8; 1024], [0usize; 64]);
    let (mut at, mut cut) = (0, None);
    while at < data.len() {
        let (res, nin, _, _) = core.read_record(&data[at..], &mut out, &mut ends);
        at += nin;
        // A record is complete on the byte that ends it, its terminator; the output of the
        // scan is not needed, so full scratch buffers are simply reused.
        if matches!(res, csv_core::ReadRecordResult::Record) {
            cut = Some(at);
        }
    }
    cut
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn file(text: &[u8]) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text).unwrap();
        f
    }

    /// All poses of `text` read in blocks of `block_bytes`, or the error message.
    fn read_all(text: &[u8], block_bytes: usize) -> Result<Vec<[f64; 3]>, String> {
        let f = file(text);
        let mut all = Vec::new();
        PoseCsv::open(f.path())
            .map_err(|e| e.to_string())?
            .for_each_block(block_bytes, Ok, |b| {
                for i in 0..b.len() {
                    all.push([b.xi_z[i], b.xi_x[i], b.phi[i]]);
                }
                Ok(())
            })
            .map_err(|e| e.to_string())?;
        Ok(all)
    }

    /// The poses as one csv reader over the whole file sees them (the reader this module
    /// replaces: `Trim::All`, columns by name).
    fn whole_file(text: &[u8]) -> Vec<[f64; 3]> {
        let mut r = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text);
        let h = r.headers().unwrap().clone();
        let col = |n: &str| h.iter().position(|x| x == n).unwrap();
        let c = [col("xi_z"), col("xi_x"), col("phi")];
        r.records()
            .map(|rec| {
                let rec = rec.unwrap();
                c.map(|i| rec[i].parse::<f64>().unwrap())
            })
            .collect()
    }

    /// A file of `n` rows with the awkward parts: CRLF, CR and LF endings, blank lines, spaces
    /// and tabs, an extra column, columns reordered, and with `quotes` quoted fields (with
    /// commas, quotes and line breaks inside).
    fn awkward(n: usize, quotes: bool) -> Vec<u8> {
        let mut t = String::from("note , phi,xi_x ,xi_z\r\n");
        for i in 0..n {
            let (z, x, p) = (
                i as f64 * 0.0123,
                (i % 13) as f64 * 0.1,
                -((i % 12) as f64) * 0.5,
            );
            let row = match (i % 6, quotes) {
                (0, _) => format!("a,{p},{x},{z}\n"),
                (1, true) => format!("\"b,\nc\", {p} ,{x},\"{z}\"\r\n"),
                (1, false) => format!("b, {p} ,{x},{z}\r\n"),
                (2, true) => format!("\n\nc,{p},\"{x}\n\",{z}\n"),
                (2, false) => format!("\n\nc,{p},{x} ,{z}\n"),
                (3, true) => format!("\"\"\"q\"\"\",{p},{x},{z}\r\n\r\n"),
                (3, false) => format!("q,{p},{x},{z}\r\n\r\n"),
                (4, _) => format!("d,{p:e},{x},{z}\r"),
                _ => format!("e,  {p}\t,{x},{z}  \n"),
            };
            t.push_str(&row);
        }
        t.into_bytes()
    }

    #[test]
    fn blocks_give_the_poses_of_the_whole_file_in_order() {
        for quotes in [true, false] {
            let text = awkward(300, quotes);
            let want = whole_file(&text);
            assert_eq!(want.len(), 300);
            for block in [1, 2, 7, 31, 64, 100, 257, 1000, 4096, BLOCK_BYTES] {
                assert_eq!(read_all(&text, block).unwrap(), want, "block {block}");
            }
        }
    }

    #[test]
    fn cut_is_a_terminator_outside_quotes() {
        let text = awkward(60, true);
        // After the header's `\r`, where a whole-file reader stands before the first record.
        let data = &text[text.iter().position(|&b| b == b'\r').unwrap() + 1..];
        for end in 1..data.len() {
            if let Some(c) = cut_point(&data[..end]) {
                assert!(is_terminator(data[c - 1]), "cut at {c} of {end}");
                // Whatever precedes the cut parses to whole records only.
                let head = [b"h1,h2,h3,h4".as_slice(), &data[..c]].concat();
                let mut r = csv::ReaderBuilder::new()
                    .flexible(true)
                    .from_reader(&head[..]);
                assert!(r
                    .records()
                    .all(|x| x.map(|x| x.len() == 4).unwrap_or(false)));
            }
        }
        assert_eq!(cut_point(b"\n1,2,3"), None);
        assert_eq!(cut_point(b"\n\"1\n,2,3"), None);
        assert_eq!(cut_point(b"\n1,2,3\n4"), Some(7));
        assert_eq!(cut_point(b"1,2,3\r\n\r\n4"), Some(6));
        assert_eq!(cut_point(b"1,\"2\r\n\",3\r\n4"), Some(10));
    }

    #[test]
    fn first_bad_line_is_reported_across_blocks() {
        let mut t = String::from("xi_z,xi_x,phi\n");
        for i in 0..3000 {
            match i {
                1200 => t.push_str("0.1,oops,0.2\n"),
                2500 => t.push_str("0.1,0.2\n"),
                _ => t.push_str(&format!("{},{},{}\n", i as f64 * 1e-3, 0.5, 0.25)),
            }
        }
        for block in [16, 100, 512, 4096, BLOCK_BYTES] {
            let f = file(t.as_bytes());
            let mut seen = Vec::new();
            let e = PoseCsv::open(f.path())
                .unwrap()
                .for_each_block(block, Ok, |b| {
                    seen.extend_from_slice(&b.xi_z);
                    Ok(())
                })
                .unwrap_err()
                .to_string();
            let name = f.path().display().to_string();
            assert_eq!(e, format!("{name}:1202: xi_x: 'oops' is not a number"));
            // What was handed on is the start of the file, in order, and stops before the bad
            // line.
            assert!(seen.len() <= 1200, "block {block}: {}", seen.len());
            for (i, z) in seen.iter().enumerate() {
                assert_eq!(*z, i as f64 * 1e-3);
            }
        }
        let t = t.replace("0.1,oops,0.2", "0.1,0.3,0.2");
        for block in [16, 4096] {
            let e = read_all(t.as_bytes(), block).unwrap_err();
            assert!(
                e.ends_with(":2502: row has 2 fields, the header has 3"),
                "{e}"
            );
        }
    }

    /// Messages name the line the bad record starts on, with CRLF, blank lines and quoted line
    /// breaks before it, at every block size.
    #[test]
    fn error_lines_with_crlf_blank_lines_and_quotes() {
        let cases: [(&[u8], &str); 7] = [
            (b"xi_z,xi_x,phi\r\n0.3,0.5,0.9\r\n0.1,abc,0\r\n", "3: xi_x: 'abc' is not a number"),
            (b"xi_z,xi_x,phi\n\n\n0.1,abc,0\n", "4: xi_x: 'abc' is not a number"),
            (b"xi_z,xi_x,phi\r\n\r\n0.3,0.5,0.9\r\n\r\n\r\n0.1,0.2,x\r\n", "6: phi: 'x' is not a number"),
            (b"xi_z,xi_x,phi\n\"0.3\",\"0.5\n\",0.9\n0.1,abc,0\n", "4: xi_x: 'abc' is not a number"),
            (b"xi_z,xi_x,phi\n0.3,0.5,0.9\n  \n", "3: row has 1 fields, the header has 3"),
            (b"xi_z,xi_x,phi\n0.3,0.5,0.9\n0.1,\xff,0\n", "3: CSV parse error: record 2 (line 3, field: 1, byte: 26): invalid utf-8: invalid UTF-8 in field 1 near byte index 0"),
            (b"xi_z,xi_x,phi\n0.3,inf,0.9\n", "2: xi_x: inf is not a finite number"),
        ];
        for (text, want) in cases {
            for block in [1, 3, 8, 64, BLOCK_BYTES] {
                let e = read_all(text, block).unwrap_err();
                assert!(e.ends_with(&format!(":{want}")), "block {block}: {e}");
            }
        }
    }

    /// A UTF-8 error keeps the csv crate's own message with the numbers of a reader of the
    /// whole file (record, line, byte), wherever the blocks are cut.
    #[test]
    fn utf8_errors_keep_the_whole_file_numbers() {
        for (i, tail) in [
            &b"n,0.1,\xff,0\n"[..],
            b"\r\n\r\nn,0.1,0.2,\xfe\r\n",
            b"n,\"0.1\n\n\",0.2,0\n\nn,\xff,1,2\n",
            b"\rn,0.1,0.2,0\r\xc3,0,1,2",
        ]
        .iter()
        .enumerate()
        {
            let mut text = awkward(40 + i, i % 2 == 0);
            text.extend_from_slice(tail);
            let mut whole = csv::Reader::from_reader(&text[..]);
            let mut record = csv::StringRecord::new();
            let want = loop {
                match whole.read_record(&mut record) {
                    Ok(true) => continue,
                    Ok(false) => panic!("no error in case {i}"),
                    Err(e) => break e.to_string(),
                }
            };
            assert!(want.contains("invalid utf-8"), "{want}");
            for block in [1, 5, 64, 300, BLOCK_BYTES] {
                let e = read_all(&text, block).unwrap_err();
                assert!(
                    e.ends_with(&want),
                    "case {i}, block {block}: {e} (want {want})"
                );
            }
        }
    }

    #[test]
    fn header_only_files_have_no_poses() {
        for text in [
            &b"xi_z,xi_x,phi"[..],
            b"xi_z,xi_x,phi\n",
            b"xi_z,xi_x,phi\r\n\r\n",
            b"\xef\xbb\xbfxi_z,xi_x,phi\n",
        ] {
            for block in [1, BLOCK_BYTES] {
                assert_eq!(read_all(text, block).unwrap(), Vec::<[f64; 3]>::new());
            }
        }
        // A file with a BOM and no final line break still reads its last row.
        assert_eq!(
            read_all(b"\xef\xbb\xbfphi,xi_z,xi_x\n1,2,3", 2).unwrap(),
            vec![[2.0, 3.0, 1.0]]
        );
        let e = read_all(b"", BLOCK_BYTES).unwrap_err();
        assert!(
            e.ends_with(":1: header: column 'xi_z' is missing (expected xi_z,xi_x,phi, got '')"),
            "{e}"
        );
    }
}
