#!/usr/bin/env bash
# same-outputs.sh BASE_REV [HEAD_REV]: are uru3's outputs byte-identical at two revisions?
#
# Builds `uru3` (release, with the quick examples) at BASE_REV and HEAD_REV (default HEAD) in
# temporary detached git worktrees, each with its own CARGO_TARGET_DIR, runs the README's quick
# examples with both binaries and compares every output file, stdout, stderr and exit status
# byte for byte. Both sides run in the same folder ($WORK/run, moved aside afterwards) with the
# binaries at the same path ($WORK/bin), so paths in messages are alike; each side uses its own
# revision's examples/ (compared too). Exit status: 0 and "identical: N files" when all match;
# 1 and a list of the differing files, each with a short diff, when not; 2 for bad arguments or a
# failed build. Not run by CI. See scripts/README.md.
#
# Environment:
#   SAME_WORK         work folder (default: a new /tmp/uru3-same.XXXXXX; must be empty or absent).
#                     It is kept: run-base/ and run-head/ hold the raw outputs, masked-base/ and
#                     masked-head/ what was compared, build-*.log the builds.
#   SAME_TARGET_BASE  CARGO_TARGET_DIR of the BASE build (default /tmp/uru3-same-target-base)
#   SAME_TARGET_HEAD  CARGO_TARGET_DIR of the HEAD build (default /tmp/uru3-same-target-head)
#                     Both are kept between runs, so a second run compiles only the two
#                     workspace crates. The worktrees are removed at exit (trap).
#   SAME_SEED_TARGET  a target folder (e.g. the repository's target/) whose release/ is copied
#                     into a CARGO_TARGET_DIR above that does not exist yet, so that the first
#                     run need not compile every dependency twice (about 3 GB each)
#
# What runs (cwd = the run folder, which holds the revision's examples/ and the inputs written
# below): `uru3 --help`, `--version` and every subcommand's --help; `eval` with --pose (table,
# --json, the CONVENTIONS §6 poses, a singular and an unreachable pose), --poses, --grid (the committed
# optimum and the two designs `design` writes) and bad input (a bad design file, a bad CSV field,
# a short pose, a missing file, --grid without a saved field); `fk` with --theta (README),
# --json, --path (a tracked path, and one that stops with status 1); `tolerance` with --pose
# (table, --json, 100 000 samples, normal distribution, a singular pose) and --grid (table,
# --json); `design` with the default spec (the README's main run, about 30 s on an idle
# 2-core machine), a small-budget spec file with zeta free and l3 apart, --field torsion and
# --field paper --strict (status 1) at small budgets, and two refused inputs; `chart` of two
# points in two shards (--shard 0/2, 1/2), a resume of a finished shard, `chart merge` of the
# two, `chart reach` (one point), `chart margin` (two margins), all at budget 20, and a refused
# preset flag; `bench` (checksum; with and without --per-source) and a refused --threads; the
# examples exact_vs_linear, walls (defaults), surface_rate on examples/optimum.toml and
# csv_floor (a revision without one of them records "missing"); `serve --port 0` on
# examples/optimum.toml and examples/reference.toml, queried with curl on every route (/,
# /viewer.js, /api/eval, /api/geometry, /api/field, /api/grid, /api/design), with the answers
# it refuses (400 on a malformed, incomplete, mistyped, non-finite, out-of-range or
# duplicated body and bad queries, 404, 405, 413, 415, 421), then stopped.
# Each command may run 900 s, one meant to be refused 20 s (status 124 after that).
# Left out (too slow for this check): chart fig8/fig9 and full-budget sweeps,
# `tolerance --grid` at the default samples, the example compare_optimisers, the browser test.
#
# Masks (only measured times and values that differ between two runs of the same binary; each
# names the file and the field; everything else is compared as it is):
#   res/design-*.stdout       the times of the "stages: NAME T s, ..." line and of "  time T s"
#   out/**/summary.json       the value of every "seconds" key (top level and stage_seconds[])
#   out/**/report.html        the times in "Run time T s (NAME T s, ...)", and the value of
#                             every "seconds" key of the summary.json it embeds (&quot;-escaped)
#   out/**/{chart,reach,margin}.csv   the cells of the `seconds` column (found by its header)
#   out/**/{chart,reach,margin}.html  the `seconds` cells of the table whose header has it
#   out/**/chart.lock         the process id it holds
#   res/chart-*.stdout        T in "(K computed now in T s)"
#   res/bench-*.stdout        the values of "seconds", "poses_per_second" and the repeat
#                             statistics ("best_/median_poses_per_second", "best_/median_/
#                             mean_/max_seconds")
#   res/example-surface_rate.stdout  the `seconds` column (last) of its table
#   res/serve-*               the server's port (from its "listening on" line) where it follows
#                             127.0.0.1:, localhost: or [::1]: in its stdout, stderr, answers
#                             and headers; the value of each answer's `date:` header
#
# Times on the 2-core development machine (shared with other builds): see scripts/README.md.
set -euo pipefail

die() {
	echo "error: $*" >&2
	exit 2
}
[[ $# -ge 1 && $# -le 2 ]] || die "usage: $0 BASE_REV [HEAD_REV]"
REPO=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
BASE=$(git -C "$REPO" rev-parse --verify --quiet "$1^{commit}") || die "$1: not a revision"
HEAD_REV=${2:-HEAD}
HEAD=$(git -C "$REPO" rev-parse --verify --quiet "$HEAD_REV^{commit}") || die "$HEAD_REV: not a revision"
for tool in cargo curl perl timeout diff cmp; do
	command -v "$tool" >/dev/null || die "$tool is needed"
done

if [[ -n ${SAME_WORK:-} ]]; then
	WORK=$SAME_WORK
	mkdir -p "$WORK"
	[[ -z $(ls -A "$WORK") ]] || die "SAME_WORK=$WORK is not empty"
else
	WORK=$(mktemp -d /tmp/uru3-same.XXXXXX)
fi
WORK=$(cd "$WORK" && pwd)
TARGET_BASE=${SAME_TARGET_BASE:-/tmp/uru3-same-target-base}
TARGET_HEAD=${SAME_TARGET_HEAD:-/tmp/uru3-same-target-head}

# The examples run, each with the folder of its source: NAME:PATH.
EXAMPLES="exact_vs_linear:crates/uru3/examples walls:crates/uru3/examples
surface_rate:crates/uru3/examples csv_floor:crates/uru3-cli/examples"

WORKTREES=()
SERVER=""
cleanup() {
	if [[ -n $SERVER ]]; then
		kill "$SERVER" 2>/dev/null || true
		wait "$SERVER" 2>/dev/null || true
	fi
	for w in "${WORKTREES[@]}"; do
		git -C "$REPO" worktree remove --force "$w" 2>/dev/null || rm -rf "$w"
	done
	git -C "$REPO" worktree prune 2>/dev/null || true
}
trap cleanup EXIT
trap 'exit 130' INT TERM

say() { echo "same-outputs: $*" >&2; }

# build SIDE REV TARGET: uru3 and the examples at REV into $WORK/bin-SIDE (with the revision's
# examples/ as $WORK/bin-SIDE/examples-dir).
build() {
	local side=$1 rev=$2 target=$3 src="$WORK/src-$1" t0=$SECONDS
	say "building $side ($(git -C "$REPO" log -1 --format='%h %s' "$rev" | cut -c1-70)) in $target"
	if [[ ! -e $target && -n ${SAME_SEED_TARGET:-} ]]; then
		[[ -d $SAME_SEED_TARGET/release ]] || die "SAME_SEED_TARGET=$SAME_SEED_TARGET has no release/"
		say "seeding $target from $SAME_SEED_TARGET/release"
		mkdir -p "$target"
		# Timestamps kept: cargo takes a dependency newer than its dependent for a change.
		cp -a "$SAME_SEED_TARGET/release" "$target/"
	fi
	WORKTREES+=("$src")
	git -C "$REPO" worktree add --detach --quiet "$src" "$rev"
	if ! (cd "$src" && CARGO_TARGET_DIR="$target" cargo build --release -p uru3-cli -p uru3 \
		--bins --examples) >"$WORK/build-$side.log" 2>&1; then
		tail -n 20 "$WORK/build-$side.log" >&2
		die "the build at $rev failed (log: $WORK/build-$side.log)"
	fi
	local bin="$WORK/bin-$side"
	mkdir -p "$bin/examples"
	cp "$target/release/uru3" "$bin/uru3"
	local e
	for e in $EXAMPLES; do
		# Only an example the revision has (the target folder may hold an older one).
		if [[ -f $src/${e#*:}/${e%%:*}.rs ]]; then
			cp "$target/release/examples/${e%%:*}" "$bin/examples/"
		fi
	done
	cp -r "$src/examples" "$bin/examples-dir"
	git -C "$REPO" worktree remove --force "$src"
	WORKTREES=()
	say "built $side in $((SECONDS - t0)) s"
}

# run NAME ARGS...: `uru3 ARGS` into res/NAME.stdout, .stderr, .status (at most $LIMIT s,
# default 900; status 124 when it ran out).
run() {
	local name=$1 rc=0
	shift
	local t0=$EPOCHREALTIME
	timeout "${LIMIT:-900}" "$WORK/bin/uru3" "$@" >"res/$name.stdout" 2>"res/$name.stderr" \
		</dev/null || rc=$?
	echo "$rc" >"res/$name.status"
	took "$name" "$t0"
}

# refused NAME ARGS...: run for input that must be refused at once (exit status 2 before any
# work): 20 s at most, so that a revision that accepts it does not run a whole design or sweep.
refused() { LIMIT=20 run "$@"; }

# took NAME START: the wall time since START into $WORK/times-$SIDE.txt (not compared).
took() { echo "$1 $(perl -e 'printf "%.2f", $ARGV[1] - $ARGV[0]' "$2" "$EPOCHREALTIME") s" >>"$WORK/times-$SIDE.txt"; }

# example NAME ARGS...: the example NAME, as run does.
example() {
	local name=$1 rc=0
	shift
	if [[ ! -x $WORK/bin/examples/$name ]]; then
		echo "missing at this revision" >"res/example-$name.status"
		return
	fi
	local t0=$EPOCHREALTIME
	timeout 900 "$WORK/bin/examples/$name" "$@" >"res/example-$name.stdout" \
		2>"res/example-$name.stderr" </dev/null || rc=$?
	echo "$rc" >"res/example-$name.status"
	took "example-$name" "$t0"
}

# request NAME METHOD PATH [CURL ARGS...]: one request to the server at $URL; the answer's
# headers into res/serve-$DESIGN/NAME.head, its body into NAME.body.
request() {
	local name=$1 method=$2 path=$3 dir="res/serve-$SERVED" rc=0
	shift 3
	curl -sS --max-time 60 -X "$method" -D "$dir/$name.head" -o "$dir/$name.body" "$@" \
		"$URL$path" 2>"$dir/$name.curl" || rc=$?
	echo "$rc" >>"$dir/$name.curl"
}

json() { printf '%s' "$1" >"res/serve-$SERVED/body.json"; }

# serve DESIGN: start `uru3 serve --port 0` on examples/DESIGN.toml, query it, stop it.
serve() {
	SERVED=$1
	local dir="res/serve-$1" i t0=$EPOCHREALTIME
	mkdir -p "$dir"
	"$WORK/bin/uru3" serve --design "examples/$1.toml" --port 0 >"$dir.stdout" 2>"$dir.stderr" \
		</dev/null &
	SERVER=$!
	URL=""
	for i in $(seq 100); do
		URL=$(grep -o 'http://[0-9.]*:[0-9]*' "$dir.stdout" 2>/dev/null | head -n 1 || true)
		[[ -n $URL ]] && break
		kill -0 "$SERVER" 2>/dev/null || break
		sleep 0.2
	done
	if [[ -z $URL ]]; then
		echo "server did not start" >"$dir/failed"
	else
		local ct=(-H 'Content-Type: application/json')
		request page GET /
		request script GET /viewer.js
		request eval POST /api/eval "${ct[@]}" --data '{"xi_z": 0.3, "xi_x": 0.5, "phi": 0.9}'
		request eval-singular POST /api/eval "${ct[@]}" --data '{"xi_z": 0, "xi_x": 0, "phi": 0}'
		request eval-unreachable POST /api/eval "${ct[@]}" --data '{"xi_z": 0, "xi_x": 1.5, "phi": 2.1}'
		request geometry POST /api/geometry "${ct[@]}" --data '{"xi_z": 0.3, "xi_x": 0.5, "phi": 0.9}'
		request geometry-unreachable POST /api/geometry "${ct[@]}" \
			--data '{"xi_z": 0, "xi_x": 1.5, "phi": 2.1}'
		request field GET '/api/field?xi_x=0.7&xi_z=2.5'
		request grid GET '/api/grid?nx=25&nz=72'
		request design GET /api/design
		request bad-json POST /api/eval "${ct[@]}" --data '{"xi_z": 0.3,'
		request bad-missing POST /api/eval "${ct[@]}" --data '{"xi_z": 0.3, "xi_x": 0.5}'
		request bad-unknown POST /api/eval "${ct[@]}" --data '{"xi_z": 0.3, "xi_x": 0.5, "phi": 0.9, "psi": 1}'
		request bad-string POST /api/eval "${ct[@]}" --data '{"xi_z": "0.3", "xi_x": 0.5, "phi": 0.9}'
		request bad-huge POST /api/eval "${ct[@]}" --data '{"xi_z": 1e999, "xi_x": 0.5, "phi": 0.9}'
		request bad-range POST /api/geometry "${ct[@]}" --data '{"xi_z": 0.3, "xi_x": 4, "phi": 0.9}'
		request bad-twice POST /api/eval "${ct[@]}" --data '{"xi_z": 0.3, "xi_z": 0.4, "xi_x": 0.5, "phi": 0.9}'
		request bad-type POST /api/eval --data '{"xi_z": 0.3, "xi_x": 0.5, "phi": 0.9}'
		json "{\"xi_z\": 0.3, \"xi_x\": 0.5, \"phi\": 0.9, \"pad\": \"$(printf '%5000s' '')\"}"
		request bad-large POST /api/eval "${ct[@]}" --data-binary "@$dir/body.json"
		request bad-field GET '/api/field?xi_x=0.7'
		request bad-grid GET '/api/grid?nx=1&nz=72'
		request bad-cells GET '/api/grid?nx=181&nz=720'
		request bad-route GET /api/nothing
		request bad-method GET /api/eval
		request bad-host GET /api/design -H 'Host: example.com'
	fi
	kill "$SERVER" 2>/dev/null || true
	wait "$SERVER" 2>/dev/null || true
	SERVER=""
	took "serve-$1" "$t0"
}

# inputs: the pose, path and spec files the runs read (the same for both sides).
inputs() {
	printf 'xi_z,xi_x,phi\n0.3,0.5,0.9\n2.0,1.1,-0.4\n4.5,0.05,1.2\n0,0,0\n0,1.5,2.1\n0.1,2.5,0.3\n' >poses.csv
	printf 'xi_z,xi_x,phi\n0.3,0.5,0.9\n2.0,1.1,-0.4\n1,abc,2\n' >poses-bad.csv
	# theta1 of each limb by `uru3 eval` along xi_x = 0.5 ... 0.7 at xi_z = 0.3, phi = 0.9.
	printf 'theta1,theta2,theta3\n%s\n%s\n%s\n%s\n%s\n%s\n' \
		0.925897013594,1.230777613832,1.508650953465 0.899492151310,1.234377783350,1.539887259876 \
		0.872504800436,1.238213409546,1.572445511721 0.844941713181,1.242278741042,1.606374132086 \
		0.816812582369,1.246567697147,1.641715841762 0.788130254736,1.251073869795,1.678505718017 \
		>path.csv
	printf 'theta1,theta2,theta3\n0.925897013594,1.230777613832,1.508650953465\n0.6,1.5,2.5\n-1.0,2.0,3.0\n' >path-bad.csv
	printf '[mechanism]\nrp = 1.0\nrb = 0.8\npsi = 1.7\nzeta = 0.1\nl2 = 1.2\nl3 = 1.3\n' >bad.toml
	printf '[spec]\nxi_x_max = 0.6\nzeta_min = -0.3\nzeta_max = 0.3\nseparate_l3 = true\nbudget = 20\nseed = 2\n' >small-spec.toml
	printf '[spec]\nzeta = 0.1\nzeta_min = -0.3\n' >bad-spec.toml
}

# runs SIDE: every command with the SIDE's binaries, outputs into $WORK/run-SIDE.
runs() {
	local side=$1 t0=$SECONDS c
	SIDE=$side
	say "running $side"
	rm -rf "$WORK/bin" "$WORK/run"
	cp -r "$WORK/bin-$side" "$WORK/bin"
	mkdir -p "$WORK/run/res"
	cp -r "$WORK/bin/examples-dir" "$WORK/run/examples"
	cd "$WORK/run"
	inputs
	local ref=examples/reference.toml opt=examples/optimum.toml

	run help --help
	run version --version
	for c in eval design chart bench fk tolerance serve; do run "help-$c" "$c" --help; done

	run design-default design
	run design-spec design --spec small-spec.toml --out out/small
	run design-torsion design --xi-x-max 0.5 --field torsion --budget 20 --out out/torsion
	run design-paper-strict design --xi-x-max 0.5 --field paper --budget 20 --strict --out out/paper
	refused design-bad-xi design --xi-x-max 5e-324 --out out/bad
	refused design-bad-spec design --spec bad-spec.toml --out out/bad

	run eval-pose eval --design $ref --pose 0.3,0.5,0.9
	run eval-pose-json eval --design $ref --pose 0.3,0.5,0.9 --json
	run eval-pose2 eval --design $ref --pose 2.0,1.1,-0.4
	run eval-pose3-json eval --design $ref --pose 4.5,0.05,1.2 --json
	run eval-singular eval --design $ref --pose 0,0,0
	run eval-singular-json eval --design $ref --pose 0,0,0 --json
	run eval-optimum eval --design $opt --pose 0.3,0.5,0.9
	run eval-unreachable eval --design $opt --pose 0,1.5,2.1
	run eval-unreachable-json eval --design $opt --pose 0,1.5,2.1 --json
	run eval-poses eval --design $ref --poses poses.csv
	run eval-grid-optimum eval --design $opt --grid 14x72
	run eval-grid-design eval --design out/design/design.toml --grid 14x72
	run eval-grid-alternative eval --design out/design/alternative/design.toml --grid 14x72
	run eval-grid-spec eval --design out/small/design.toml --grid 5x12
	refused eval-bad-design eval --design bad.toml --pose 0.3,0.5,0.9
	refused eval-bad-csv eval --design $ref --poses poses-bad.csv
	refused eval-bad-pose eval --design $ref --pose 0.3,0.5
	refused eval-bad-missing eval --design missing.toml --pose 0.3,0.5,0.9
	refused eval-bad-grid eval --design $ref --grid 4x4

	run fk-theta fk --design $ref --theta=-0.62404,-0.63695,-0.656366
	run fk-theta-json fk --design $ref --theta=-0.62404,-0.63695,-0.656366 --json
	run fk-optimum fk --design $opt --theta 0.5,0.5,0.5
	run fk-path fk --design $ref --path path.csv --start 0.3,0.5,0.9
	run fk-path-stops fk --design $ref --path path-bad.csv --start 0.3,0.5,0.9

	run tolerance-pose tolerance --design $ref --pose 0.3,0.5,0.9
	run tolerance-pose-json tolerance --design $ref --pose 0.3,0.5,0.9 --json
	run tolerance-pose-100k tolerance --design $ref --pose 0.3,0.5,0.9 --samples 100000
	run tolerance-normal tolerance --design $ref --pose 2.0,1.1,-0.4 --samples 2000 \
		--distribution normal --seed 7
	run tolerance-singular-json tolerance --design $ref --pose 0,0,0 --json
	run tolerance-grid tolerance --design $opt --grid 3x6 --samples 200
	run tolerance-grid-json tolerance --design $opt --grid 2x3 --samples 100 --json

	local sweep=(--xi-x-max 0.3,0.6 --zeta 0 --budget 20 --quiet)
	run chart-shard0 chart "${sweep[@]}" --shard 0/2 --out out/shard0
	run chart-shard1 chart "${sweep[@]}" --shard 1/2 --out out/shard1
	run chart-resume chart "${sweep[@]}" --shard 0/2 --out out/shard0
	run chart-merge chart merge --out out/merged out/shard0 out/shard1
	run chart-reach chart reach --zeta 0.2 --budget 20 --quiet --out out/reach
	run chart-margin chart margin --margin 0.05,0.1 --budget 20 --quiet --out out/margin
	refused chart-bad chart fig8 --xi-x-max 0.3 --out out/bad-chart

	run bench-checksum bench --design $ref --poses poses.csv --repeat 1000 --threads 1
	run bench-per-source bench --design $ref --poses poses.csv --repeat 100 --per-source
	refused bench-bad bench --design $ref --poses poses.csv --threads 10000

	example exact_vs_linear
	example walls
	example surface_rate $opt
	example csv_floor poses.csv

	serve optimum
	serve reference

	rm -f res/serve-*/body.json
	cd "$WORK"
	mv "$WORK/run" "$WORK/run-$side"
	say "ran $side in $((SECONDS - t0)) s"
}

# The masks of the header, as a perl filter: mask.pl SRC DST copies SRC's examples/, out/ and
# res/ to DST with the masks applied.
cat >"$WORK/mask.pl" <<'PERL'
use strict;
use warnings;
use File::Find;
use File::Path qw(make_path);
use File::Basename qw(dirname);

my ($src, $dst) = @ARGV;

# The fields of a CSV line, as their raw text (quotes kept).
sub fields {
    my ($line) = @_;
    my @f;
    while ($line =~ /\G("(?:[^"]|"")*"|[^,"]*)(,|$)/g) {
        push @f, $1;
        last if $2 eq '';
    }
    return @f;
}

# A CSV table: the cells of the column named $name.
sub mask_csv_column {
    my ($text, $name) = @_;
    my @lines = split /\n/, $text, -1;
    return $text unless @lines;
    my @head = fields($lines[0]);
    my ($k) = grep { $head[$_] eq $name } 0 .. $#head;
    return $text unless defined $k;
    for my $i (1 .. $#lines) {
        next if $lines[$i] eq '';
        my @f = fields($lines[$i]);
        $f[$k] = '#' if $k <= $#f;
        $lines[$i] = join ',', @f;
    }
    return join "\n", @lines;
}

# An HTML page: in each table whose header row has a cell $name, that column's cells.
sub mask_html_column {
    my ($text, $name) = @_;
    $text =~ s{(<table\b.*?</table>)}{
        my $table = $1;
        my ($head) = $table =~ m{(<tr\b(?:(?!</tr>).)*<th\b.*?</tr>)}s;
        my @th = defined $head ? ($head =~ m{<th\b[^>]*>(.*?)</th>}gs) : ();
        my ($k) = grep { $th[$_] eq $name } 0 .. $#th;
        if (defined $k) {
            $table =~ s{(<tr\b[^>]*>)(.*?)(</tr>)}{
                my ($open, $row, $close) = ($1, $2, $3);
                my $i = 0;
                $row =~ s{(<td\b[^>]*>)(.*?)(</td>)}{$i++ == $k ? "$1#$3" : "$1$2$3"}gse;
                "$open$row$close"
            }gse;
        }
        $table
    }gse;
    return $text;
}

# The times of a list "NAME T s, NAME T s".
sub mask_stage_list { my ($s) = @_; $s =~ s/ \S+ s(?=, |$)/ # s/g; return $s }

# The port the server of res/serve-NAME printed.
my %port;
sub port_of {
    my ($name) = @_;
    return $port{$name} if exists $port{$name};
    my $p;
    if (open my $fh, '<', "$src/res/serve-$name.stdout") {
        local $/;
        my $out = <$fh> // '';
        ($p) = $out =~ m{http://[0-9.]+:([0-9]+)};
    }
    return $port{$name} = $p;
}

sub mask {
    my ($rel, $t) = @_;
    if ($rel =~ m{^res/design-[^/]*\.stdout$}) {
        $t =~ s/^(stages:)(.*)$/$1 . mask_stage_list($2)/gme;
        $t =~ s/^(  time )\S+( s)$/$1#$2/gm;
    }
    if ($rel =~ m{(^|/)summary\.json$}) {
        $t =~ s/("seconds": )[-+0-9.eE]+/$1#/g;
    }
    if ($rel =~ m{^out/.*report\.html$}) {
        $t =~ s{(Run time )\S+( s)( \(([^)]*)\))?}{$1 . '#' . $2 . (defined $3 ? ' (' . mask_stage_list($4) . ')' : '')}ge;
        $t =~ s/(&quot;seconds&quot;: )[-+0-9.eE]+/$1#/g;
    }
    if ($rel =~ m{^out/(.*/)?(chart|reach|margin)\.csv$}) {
        $t = mask_csv_column($t, 'seconds');
    }
    if ($rel =~ m{^out/(.*/)?(chart|reach|margin)\.html$}) {
        $t = mask_html_column($t, 'seconds');
    }
    if ($rel =~ m{^out/(.*/)?chart\.lock$}) {
        $t =~ s/^[0-9]+/#/;
    }
    if ($rel =~ m{^res/chart-[^/]*\.stdout$}) {
        $t =~ s/(computed now in )\S+( s\))/$1#$2/g;
    }
    if ($rel =~ m{^res/bench-[^/]*\.stdout$}) {
        $t =~ s/("(?:(?:best_|median_|mean_|max_)?seconds|(?:best_|median_)?poses_per_second)": )[-+0-9.eE]+/$1#/g;
    }
    if ($rel eq 'res/example-surface_rate.stdout') {
        my @lines = split /\n/, $t, -1;
        my $in_table = 0;
        for (@lines) {
            if (/\sseconds\s*$/) { $in_table = 1; next }
            $in_table = 0 if $_ eq '';
            s/\S+(\s*)$/#$1/ if $in_table;
        }
        $t = join "\n", @lines;
    }
    if ($rel =~ m{^res/serve-([a-z]+)(\.|/)}) {
        my $p = port_of($1);
        $t =~ s/(127\.0\.0\.1|localhost|\[::1\]):$p\b/$1:PORT/g if defined $p;
        $t =~ s/^(date: )[^\r\n]*/$1#/gmi if $rel =~ /\.head$/;
    }
    return $t;
}

for my $top (qw(examples out res)) {
    next unless -d "$src/$top";
    find({ no_chdir => 1, wanted => sub {
        return unless -f $_;
        my $rel = substr($_, length($src) + 1);
        open my $in, '<:raw', $_ or die "$_: $!";
        my $t = do { local $/; <$in> } // '';
        close $in;
        $t = mask($rel, $t);
        make_path(dirname("$dst/$rel"));
        open my $out, '>:raw', "$dst/$rel" or die "$dst/$rel: $!";
        print $out $t;
        close $out or die "$dst/$rel: $!";
    } }, "$src/$top");
}
PERL

T0=$SECONDS
say "work folder $WORK"
build base "$BASE" "$TARGET_BASE"
T_BUILD_BASE=$((SECONDS - T0))
if [[ $HEAD == "$BASE" ]]; then
	say "BASE and HEAD are the same commit: one build, run twice (a check that the runs repeat)"
	cp -r "$WORK/bin-base" "$WORK/bin-head"
	T_BUILD_HEAD=0
else
	T1=$SECONDS
	build head "$HEAD" "$TARGET_HEAD"
	T_BUILD_HEAD=$((SECONDS - T1))
fi
T1=$SECONDS
runs base
T_RUN_BASE=$((SECONDS - T1))
T1=$SECONDS
runs head
T_RUN_HEAD=$((SECONDS - T1))

perl "$WORK/mask.pl" "$WORK/run-base" "$WORK/masked-base"
perl "$WORK/mask.pl" "$WORK/run-head" "$WORK/masked-head"

cd "$WORK"
mapfile -t FILES < <({
	(cd masked-base && find . -type f)
	(cd masked-head && find . -type f)
} | sed 's|^\./||' | LC_ALL=C sort -u)
DIFFERING=0
for f in "${FILES[@]}"; do
	if [[ ! -f masked-base/$f ]]; then
		echo "only in head: $f"
	elif [[ ! -f masked-head/$f ]]; then
		echo "only in base: $f"
	elif cmp -s "masked-base/$f" "masked-head/$f"; then
		continue
	else
		echo "differs: $f ($(cmp "masked-base/$f" "masked-head/$f" 2>&1 | sed 's/.* differ: //; s/^cmp: //'))"
		diff -u --label "base/$f" --label "head/$f" "masked-base/$f" "masked-head/$f" |
			sed -n '3,16p' | cut -c1-200 | sed 's/^/    /' || true
	fi
	DIFFERING=$((DIFFERING + 1))
done
say "times: build base ${T_BUILD_BASE} s, build head ${T_BUILD_HEAD} s, runs base ${T_RUN_BASE} s," \
	"runs head ${T_RUN_HEAD} s, total $((SECONDS - T0)) s; outputs kept in $WORK"
if [[ $DIFFERING -eq 0 ]]; then
	echo "identical: ${#FILES[@]} files"
	exit 0
fi
echo "different: $DIFFERING of ${#FILES[@]} files (base $(git -C "$REPO" rev-parse --short "$BASE"), head $(git -C "$REPO" rev-parse --short "$HEAD"))"
exit 1
