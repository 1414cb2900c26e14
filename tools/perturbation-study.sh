#!/bin/sh
# The perturbation study (docs/perturbations.md): each docs/sweeps/perturb-*.toml grid as one
# sweep into runs/perturb/<axis>, in the movable-furniture apartment (the same geometry as the
# default one). About 90 minutes on 2 cores; rerun to resume. Extra arguments go to every sweep
# (e.g. --workers 2).
set -e
cd "$(dirname "$0")/.."
for grid in docs/sweeps/perturb-*.toml; do
    axis=$(basename "$grid" .toml | sed 's/^perturb-//')
    out=runs/perturb/$axis
    resume=""
    [ -f "$out/sweep.duckdb" ] && resume="--resume"
    python -m psl_repro sweep --grid "$grid" --out "$out" --map psl_repro/data/apartment-movable.toml $resume "$@"
done
