"""glx: actively learning GP models of dynamical systems (Tang et al., 2022)."""

from glx.config import register as _register_schema

_register_schema()
