"""A generic fixed-step FMI 2.0 and 3.0 co-simulation master on fmpy, and what goes around it.

- system: components (read-only), connections and the master's error;
- instance: one loaded FMU instance (fmpy), its log and its raw C functions;
- plan: the wiring plan (what is read from and written to each instance every step);
- rowlog: the logged rows, in chunks; csvout: the CSV writer;
- checkpoint: FMU states saved at the end of a run and restored to resume it;
- options: `RunOptions`, how a run goes (times, coupling, logging, files, callbacks), checked once;
- master: `simulate`, plan -> load -> initialise -> loop -> finish;
- scenario: scenario files (TOML), read into a Scenario that is never changed; ssp: SSP 1.0 export.

Nothing here knows the ball, the plate or any FMU by name.
"""
