"""glx: actively learning GP models of dynamical systems (Tang et al., 2022)."""
