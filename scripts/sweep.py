"""Parameter studies of the paper's experiments on Dask distributed (``ns_drake.studies``).

The paper tuned its gains with "a preliminary study in simulation containing 30 trials for
each experiment"; this runs such studies: a grid or random samples over any scenario keys,
N seeded trials per point, on an embedded LocalCluster (loopback, one process per core) or
an existing scheduler. Writes OUT/results.csv (one row per trial; a re-run skips finished
trials), OUT/summary_<measure>.csv and OUT/<measure>.png (line or heat map).

    python scripts/sweep.py --experiment contact --param controller.T=0.1:0.3:5 \\
        --param controller.d=0.8,1.2,1.6 --trials 3 --duration 5 [--surface-jitter 0.0005]
        [--random N] [--seed S] [--set key=value ...] [--workers N | --scheduler tcp://H:P]
        [--out results/sweep] [--measure force_error_mean_n] [--retry-errors]
    python scripts/sweep.py --benchmark-speedup    # JSON: 1 vs 2 workers on the same study

A bad --param, --set or key exits 2 with one line naming the key, before a cluster starts.
"""

from ns_drake.studies.cli import main

# The guard is required, not style: Dask starts its workers with multiprocessing "spawn",
# which re-imports this file in every worker process.
if __name__ == "__main__":
    raise SystemExit(main())
