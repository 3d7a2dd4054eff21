"""Analysis on top of the components: the one-call API (api), the built-in FMUs in scenarios
(builtin) and their roles (roles), runs and their summaries (runs, results), where outputs go
(outputs), figures (plot, animate, report), FMI cross-check export (crosscheck), sweeps on Dask
(sweep, with the built-in sweep files in builtin_sweeps) and the benchmark (bench)."""
