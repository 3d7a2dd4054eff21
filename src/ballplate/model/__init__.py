"""Pure models of the ball between floor and board, no FMI: the single source of truth of every FMU.

- rolling: the rolling constraint, eq. 12-14 (the continuous-time equations; the tests check the
  plant and the time-state form against it);
- pantograph: five-bar kinematics, Jacobian and singularity measures, Sec. 4.1, eq. 22-27;
- plant: pantograph, board and ball under joint speeds held over a step (zero-order hold);
- lq: the time-state form (eq. 20) and the LQ design for tau increasing and decreasing;
- linalg: the small dense linear algebra lq, schedule and timestate need, in plain Python;
- schedule: the closed-form path of an excursion and the safe choice of design and direction;
- timestate: the sampled time-state controller, Sec. 3 and 4.3;
- orientation: the rolling ball's orientation, unit quaternions and their exact advance over a step;
- attitude: loops of the ball with the board angle held still, which turn it at the goal (beyond the paper);
- sensor: the ball sensor's noise, latency and orientation noise, seeded per reading;
- reference: the in-process closed loop that a co-simulation must reproduce.

Units are SI (m, rad, s). Nothing here imports another part of ballplate. A pythonfmu FMU carries
the whole package (fmu/build.py ships every module); what it imports (everything but rolling and
reference, which only the tests and the analysis import) needs no numpy. The native FMUs carry its
C mirror, ballplate/cmodel/.
"""
