"""One naming scheme for options and info keys (docs/PYTHON.md, "Names"): the trainer's YAML
keys without their section (v_min_pu, pf_tolerance_pu, seasonal_amplitude, ...), prefixed by
the solver where two solvers' options meet (pf_*, opf_*). The names of before are accepted for
one release with a DeprecationWarning."""

import warnings


def renamed(given, names, where, stacklevel=3):
    """``given`` (keyword arguments under old names) as new names, warning once per name.

    names: {old: new}. TypeError for a name that is neither, or for an old and a new name
    given together (the caller passes its new-named arguments as ``new_given``)."""
    out = {}
    for old, value in given.items():
        if old not in names:
            raise TypeError(f"{where}() got an unexpected keyword argument '{old}'")
        new = names[old]
        warnings.warn(f"{where}({old}=...) is deprecated: use {new}= (the old name goes in the next release)",
                      DeprecationWarning, stacklevel=stacklevel)
        out[new] = value
    return out


def merge(new_given, old_given, where):
    """The new-named arguments with the renamed old ones; TypeError when both name one option."""
    both = sorted(k for k, v in old_given.items() if new_given.get(k) is not None)
    if both:
        raise TypeError(f"{where}(): {', '.join(both)} given twice (under its old and its new name)")
    return {**new_given, **old_given}


class Info(dict):
    """An info dict that still answers the keys of before (vmin, vmax) for one release, with a
    DeprecationWarning; they are not among its keys."""

    OLD_KEYS = {"vmin": "v_min_pu", "vmax": "v_max_pu"}

    def __missing__(self, key):
        new = self.OLD_KEYS.get(key)
        if new is None or new not in self:
            raise KeyError(key)
        warnings.warn(f"info[{key!r}] is deprecated: use info[{new!r}] (the old key goes in the next release)",
                      DeprecationWarning, stacklevel=2)
        return self[new]

    def get(self, key, default=None):
        return self[key] if key in self or key in self.OLD_KEYS and self.OLD_KEYS[key] in self else default
