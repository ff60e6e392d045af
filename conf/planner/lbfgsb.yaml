# L-BFGS-B via botorch's batched port; restarts solved together, best wins.
_target_: glx.planning.LbfgsbPlanner
restarts: 8
maxiter: 200
ftol: 1.0e-9
gtol: 1.0e-6
maxcor: 10
least_squares: lm   # steering (eqs. 14, 18): lm (bounded Levenberg-Marquardt) | lbfgsb
lm_restarts: 8      # LM starts: zero actions first, then uniform random ones (as L-BFGS-B's)
lm_maxiter: 100     # LM iterations per start (300: lower reach costs on a quarter of the
                    # cart-pole's problems, up to 13 %, for 1.8x the steering time;
                    # benchmarks/results/planning.md)
lm_ftol: 1.0e-10     # an LM start stops when a step gains less than this share
