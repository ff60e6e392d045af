# L-BFGS-B via botorch's batched port; restarts solved together, best wins.
_target_: glx.planning.LbfgsbPlanner
restarts: 8
maxiter: 200
ftol: 1.0e-9
gtol: 1.0e-6
maxcor: 10
