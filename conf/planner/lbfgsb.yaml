# L-BFGS-B via botorch's batched port; restarts solved together, best wins.
_target_: glx.planning.LbfgsbPlanner
restarts: 8
maxiter: 200
ftol: 1.0e-9
gtol: 1.0e-6
maxcor: 10
least_squares: lm   # steering (eqs. 14, 18): ms (multiple shooting) | lm (single-shooting
                    # bounded Levenberg-Marquardt) | lbfgsb
lm_restarts: 8      # ms and LM starts: zero actions first, then uniform random ones
lm_maxiter: 100     # LM iterations per start (300: lower reach costs on a quarter of the
                    # cart-pole's problems, up to 13 %, for 1.8x the steering time;
                    # benchmarks/results/planning.md)
lm_ftol: 1.0e-10     # an LM start stops when a step gains less than this share
ms_maxiter: 20      # multiple-shooting iterations per start
ms_ftol: 1.0e-10    # an ms start stops when a step gains less than this share of the merit
ms_dtol: 1.0e-8     # ... and its weighted defects |W d|^2 are below this
