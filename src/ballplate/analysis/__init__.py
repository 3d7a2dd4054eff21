"""Analysis on top of the components: the paper case in one place (case), run summaries
(results), figures (plot), FMI cross-check export (crosscheck), sweeps on Dask (sweep) and the
benchmark (bench)."""
