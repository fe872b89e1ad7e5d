#!/usr/bin/env bash
# A new user's first hour, timed: clone a checkout into a temporary folder, make a fresh
# venv, install as the README's first lines say, then follow the README's path for "your
# own robot" with a UR5 scenario of the user's (ur5_line.toml copied and changed, as
# docs/ARCHITECTURE.md "Your own URDF robot" says), run it and write its report.
#
#   docs/tools/fresh_clone_trial.sh SOURCE [WORKDIR]
#
# SOURCE: a git checkout (a path or URL; its committed HEAD is what is cloned). WORKDIR: an
# empty or absent folder to work in (default: a new folder under $TMPDIR, kept afterwards
# so the report can be looked at). Needs network access to PyPI for the install.
# Prints each step's wall time in seconds and the time from the clone to the first report;
# the report is WORKDIR/user/reports/my_ur5/report.html.
set -euo pipefail

if [[ $# -lt 1 || $# -gt 2 ]]; then
    echo "usage: $0 SOURCE [WORKDIR]" >&2
    exit 2
fi
SOURCE=$1
WORK=${2:-$(mktemp -d "${TMPDIR:-/tmp}/fresh-clone-trial.XXXXXX")}
mkdir -p "$WORK"
if [[ -n "$(ls -A "$WORK")" ]]; then
    echo "$0: WORKDIR $WORK is not empty" >&2
    exit 2
fi
PYTHON=${PYTHON:-python3}

declare -a STEPS=()
T0=$(date +%s.%N)

# step NAME COMMAND...: run it, record its wall time (s); stop the trial when it fails
step() {
    local name=$1
    shift
    local t=$(date +%s.%N)
    echo "== $name: $*"
    if ! "$@"; then
        echo "$0: step '$name' failed: $*" >&2
        exit 1
    fi
    local dt
    dt=$(echo "$(date +%s.%N) - $t" | bc)
    STEPS+=("$(printf '%-10s %8.1f s' "$name" "$dt")")
    echo "== $name: ${dt} s"
}

step clone git clone --quiet "$SOURCE" "$WORK/clone"
cd "$WORK/clone"

# the README's first command, minus its paper-suite run (the trial runs the user's file)
step venv "$PYTHON" -m venv .venv
# shellcheck disable=SC1091
. .venv/bin/activate
step install pip install --quiet -c constraints.txt -e .

# the user's own scenario: the shipped UR5 file, renamed, its sphere made smaller and
# moved 10 mm along +x, the motion 3 s instead of 4 (docs/ARCHITECTURE.md "Your own URDF
# robot": copy scenarios/data/ur5_line.toml and change it)
mkdir -p "$WORK/user"
cd "$WORK/user"
write_scenario() {
    sed -e 's/^name = "ur5_line"/name = "my_ur5"/' \
        -e 's/^duration_s = 4.0/duration_s = 3.0/' \
        -e 's/^centre_mm = \[156.2, 144.5, 567.5\]/centre_mm = [166.2, 144.5, 567.5]/' \
        -e 's/^radius_mm = 50.0/radius_mm = 40.0/' \
        "$WORK/clone/scenarios/data/ur5_line.toml" >my_ur5.toml
    # every change must have applied: the shipped file changing would make this a copy
    grep -q '^name = "my_ur5"' my_ur5.toml &&
        grep -q '^duration_s = 3.0' my_ur5.toml &&
        grep -q '^centre_mm = \[166.2' my_ur5.toml &&
        grep -q '^radius_mm = 40.0' my_ur5.toml
}
step scenario write_scenario

# the README's "Using it" lines for a scenario file of one's own and for its report
step run python -m bench run --scenario my_ur5.toml --out results/my_ur5
step report python -m bench report results/my_ur5 --out reports/my_ur5
test -f reports/my_ur5/report.html

echo
echo "fresh-clone trial of $SOURCE in $WORK"
printf '%s\n' "${STEPS[@]}"
printf 'time to first report: %.1f s\n' "$(echo "$(date +%s.%N) - $T0" | bc)"
echo "report: $WORK/user/reports/my_ur5/report.html"
