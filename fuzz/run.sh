#!/usr/bin/env bash
# Run each fuzz target of uru3's input parsers for SECONDS (default 180) seconds:
#   fuzz/run.sh [SECONDS]
# Installs cargo-fuzz if missing. cargo fuzz needs nightly compiler features; with only a
# stable toolchain, RUSTC_BOOTSTRAP=1 makes it accept them. SANITIZER (default none: the
# parsers are safe Rust, so panics, overflows (debug assertions are on) and hangs are what is
# looked for; set SANITIZER=address for ASan). Crashes land in fuzz/artifacts/TARGET/; copy
# each into crates/uru3-cli/tests/fuzz_regressions/TARGET/ so that the tests replay it.
set -euo pipefail
seconds="${1:-180}"
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here"
if ! cargo fuzz --version >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked
fi
export RUSTC_BOOTSTRAP=1
sanitizer="${SANITIZER:-none}"
for target in design_file spec_file pose_csv; do
    mkdir -p "corpus/$target"
    # Seed corpora: the committed examples and the regression inputs.
    case "$target" in
        design_file) cp ../examples/*.toml "corpus/$target/" 2>/dev/null || true ;;
        spec_file) printf '[spec]\nxi_x_max = 1.3\nzeta_min = -0.3\nzeta_max = 0.3\nbudget = 100\n[chart]\nzeta = "-0.2:0.2:0.1"\n' >"corpus/$target/spec.toml" ;;
        pose_csv) printf '\x05phi,xi_z,xi_x\r\n0.9,0.3,0.5\r\n"1",2,\n' >"corpus/$target/poses.csv" ;;
    esac
    cp ../crates/uru3-cli/tests/fuzz_regressions/"$target"/* "corpus/$target/" 2>/dev/null || true
    echo "== $target: ${seconds} s"
    cargo fuzz run -s "$sanitizer" -a "$target" "corpus/$target" -- \
        -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1
done
