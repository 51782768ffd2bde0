#!/usr/bin/env bash
# benches/ab/run.sh REV bc5 [MAP [SIZE [ROUNDS]]]
# benches/ab/run.sh REV tess [N [THREADS [ROUNDS]]]
#
# Times this working tree's tessera against commit REV's, alternating call by call in one
# process (see README.md). REV's source is exported to target/base once per commit.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
rev="${1:?usage: run.sh REV bc5|tess [ARGS]}"
shift
want="$(git -C "$root" rev-parse --verify --quiet "$rev^{commit}")" ||
  { echo "run.sh: $rev is not a commit of $root" >&2; exit 2; }
base="$here/target/base"
if [ "$(cat "$base/.rev" 2>/dev/null)" != "$want" ]; then
  rm -rf "$base"
  mkdir -p "$base"
  git -C "$root" archive "$want" | tar -x -C "$base"
  # The same crate a second time, under another name, so that both link into one program.
  sed -i '0,/^name = "tessera"$/s//name = "tessera_base"/' "$base/Cargo.toml"
  echo "$want" >"$base/.rev"
fi
cd "$here"
exec cargo run --release --quiet -- "$@"
