"""The methods glx offers: the options of ``conf/method/``, in the order tables list them."""

from __future__ import annotations

from hydra.utils import get_class

from glx.config import group_file, group_options
from glx.methods.base import Method


def method_class(name: str) -> type[Method]:
    """The class ``conf/method/<name>.yaml`` builds (its ``_target_``)."""
    cls = get_class(group_file("method", name)["_target_"])
    if not (isinstance(cls, type) and issubclass(cls, Method)):
        raise TypeError(f"conf/method/{name}.yaml: {cls} is not a glx Method")
    return cls


def method_names() -> list[str]:
    """Every ``method=`` option, ordered by its class's ``Method.order`` (then name).

    The one list of methods: the report, the study and the benchmarks take it from
    here, so a new method is its module, its YAML and its horizons.
    """
    return sorted(group_options("method"), key=lambda n: (method_class(n).order, n))


def paper_methods() -> list[str]:
    """The paper's methods (Sepa, Info, Glob, iGlob), in ``method_names`` order."""
    return [n for n in method_names() if method_class(n).in_paper]


def new_methods() -> list[str]:
    """glx's own planned methods beyond the paper, in ``method_names`` order."""
    return [n for n in method_names()
            if not method_class(n).in_paper and not method_class(n).from_field
            and method_class(n).family != "baseline"]


def field_methods() -> list[str]:
    """The field's standard methods (greedy, RHC, OPAX, IMSPE), in ``method_names`` order."""
    return [n for n in method_names() if method_class(n).from_field]


if __name__ == "__main__":  # python -m glx.methods.catalog: the list for shell scripts
    print(",".join(method_names()))
