"""FMU variables of every numeric FMI type, read and written as float signals.

A Real or Float signal passes as it is. An Integer, Enumeration or Int/UInt signal is
read as a float and rounded to the nearest integer when set (a value outside the type's
range is a `ValueError` naming the variable). A Boolean is read as 0.0 or 1.0 and set
true where the value is above 0.5. An FMI 3.0 array ``y`` of shape ``(2, 3)`` is the
six signals ``y[0]`` ... ``y[5]``, row-major, its shape taken from the model description
(a dimension given by a structural parameter takes that parameter's start value).
String, Binary and Clock variables are refused where they would become signals.

Names: python-control keeps ``.`` for ``system.signal``, so a variable named
``Input.TLiquid`` (every Modelica library model's are) becomes the signal
``Input_TLiquid``; every other character (brackets, ``der(x)``, quotes, spaces) stays.
The mapping is one-to-one over all of an FMU's variables (`NameMap`): where the renamed
name is another variable's, a suffix ``_2``, ``_3``, ... tells them apart. A block
shows its mapping in its repr, and takes either name wherever it takes one.
"""

import math

import numpy as np

__all__ = ["REAL", "Signals", "NameMap", "block_name", "flat_labels", "refuse_unsupported"]

#: FMI types and the fmpy accessor suffix that reads and writes them.
_FMI2 = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}
_FMI3 = {
    **{
        t: t
        for t in (
            "Float32",
            "Float64",
            "Int8",
            "UInt8",
            "Int16",
            "UInt16",
            "Int32",
            "UInt32",
            "Int64",
            "UInt64",
            "Boolean",
        )
    },  # fmt: skip
    "Enumeration": "Int64",
}
_UNSUPPORTED = ("String", "Binary", "Clock")
#: The floating-point types: the only ones a continuous signal can have.
REAL = ("Real", "Float64", "Float32")


def _range(accessor):
    """The range of an integer accessor's type, or None for floats and Booleans."""
    if accessor in ("Integer", "Int32"):
        return -(2**31), 2**31 - 1
    for bits in (8, 16, 32, 64):
        if accessor == f"Int{bits}":
            return -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
        if accessor == f"UInt{bits}":
            return 0, 2**bits - 1
    return None


def size(variable):
    """The number of values of a variable (1 for a scalar)."""
    return math.prod(getattr(variable, "shape", None) or ())


def block_name(name):
    """A python-control system name from an FMU's model name: ``.`` becomes ``_``.

    Examples
    --------
    >>> block_name("Modelica.Blocks.Math.Add")
    'Modelica_Blocks_Math_Add'
    """
    return str(name).replace(".", "_")


class NameMap:
    """FMU variable name <-> python-control signal name, one-to-one over an FMU.

    Parameters
    ----------
    names : iterable of str
        Every variable name of the FMU, in its description's order.

    Examples
    --------
    >>> names = NameMap(["Input.TLiquid", "Input_TLiquid", "der(x)", "'a b'"])
    >>> names.signal("Input.TLiquid"), names.signal("Input_TLiquid"), names.signal("der(x)")
    ('Input_TLiquid_2', 'Input_TLiquid', 'der(x)')
    >>> names.fmu("Input_TLiquid_2")
    'Input.TLiquid'
    """

    def __init__(self, names):
        names = list(names)
        taken = {n for n in names if "." not in n}  # names that stay as they are
        self._to_signal = {}
        for name in names:
            if "." not in name:
                self._to_signal[name] = name
                continue
            base = candidate = name.replace(".", "_")
            k = 2
            while candidate in taken:
                candidate, k = f"{base}_{k}", k + 1
            taken.add(candidate)
            self._to_signal[name] = candidate
        self._to_fmu = {v: k for k, v in self._to_signal.items()}

    def signal(self, name):
        """The python-control name of FMU variable ``name``."""
        return self._to_signal.get(name, name)

    def fmu(self, name):
        """The FMU variable of a python-control name (or of an FMU name, as it is)."""
        return self._to_fmu.get(name, name)

    def renamed(self):
        """``{FMU name: signal name}`` of the variables whose names changed."""
        return {k: v for k, v in self._to_signal.items() if k != v}


def flat_labels(variable, names=None):
    """The signal names of a variable: its name, or ``name[i]`` for each array entry;
    renamed by ``names`` (a `NameMap`) where python-control needs it."""
    name = variable.name if names is None else names.signal(variable.name)
    shape = getattr(variable, "shape", None)
    if not shape:
        return [name]
    return [f"{name}[{i}]" for i in range(math.prod(shape))]


def refuse_unsupported(path, variables, what):
    """The message that refuses the first String, Binary or Clock variable among
    ``variables`` as a ``what`` ("input", "output", ...), or None if there is none."""
    for v in variables:
        if v.type in _UNSUPPORTED:
            return (f"{path}: {v.name} is a {v.type} {what}; only Real, Float, Integer, "
                    "Enumeration and Boolean variables become signals")  # fmt: skip
    return None


class Signals:
    """Some variables of one FMU, read and written as one float vector.

    Parameters
    ----------
    variables : list of fmpy.model_description.ModelVariable
    version : {"2.0", "3.0"}
    names : NameMap, optional
        The signal names of the FMU's variables (their own by default).

    Attributes
    ----------
    labels : list of str
        One name per value (`flat_labels` of every variable).
    variables : list
    """

    def __init__(self, variables, version, names=None):
        self.variables = list(variables)
        self.version = version
        accessors = _FMI2 if version == "2.0" else _FMI3
        self.labels = [lbl for v in self.variables for lbl in flat_labels(v, names)]
        self._groups = {}  # accessor -> (refs, positions in the vector, variables, sizes)
        position = 0
        for v in self.variables:
            accessor = accessors.get(v.type)
            if accessor is None:
                raise ValueError(f"{v.name} is a {v.type} variable, which FMI {version} "
                                 "signals cannot carry")  # fmt: skip
            n = size(v)
            refs, where, members, sizes = self._groups.setdefault(accessor, ([], [], [], []))
            refs.append(v.valueReference)
            where.extend(range(position, position + n))
            members.append(v)
            sizes.append(n)
            position += n
        self.size = position

    def starts(self):
        """The variables' start values from the description, as the vector `set` takes
        (``true``/``false`` as 1/0; an array's entries row-major; 0 where none is given)."""
        out = []
        for v in self.variables:
            n = size(v)
            text = v.start
            if text is None:
                out.extend([0.0] * n)
                continue
            words = str(text).replace(",", " ").split()
            values = [1.0 if w == "true" else 0.0 if w == "false" else float(w) for w in words]
            out.extend(values if len(values) == n else values[:1] * n)
        return np.array(out, dtype=float)

    def _function(self, verb, accessor):
        return f"fmi{self.version[0]}{verb}{accessor}"

    def _get_arguments(self, refs, n):
        return (refs,) if self.version == "2.0" else (refs, n)

    def get(self, fmu, fail):
        """The values as floats.

        ``fail(function, variable, exc, call)`` builds the exception raised where a call
        fails: ``function`` is the FMI function's name, ``variable`` the first variable the
        FMU refuses alone, or the list of the variables asked where no one can be named.
        """
        out = np.empty(self.size)
        for accessor, (refs, where, members, sizes) in self._groups.items():
            call = getattr(fmu, "get" + accessor)
            try:
                values = call(*self._get_arguments(refs, len(where)))
            except Exception as exc:
                alone = [self._get_arguments([r], n) for r, n in zip(refs, sizes, strict=True)]
                culprit = _culprit(call, members, alone)
                raise fail(self._function("Get", accessor), culprit or members, exc,
                           call) from exc  # fmt: skip
            out[where] = np.asarray(values, dtype=float)
        return out

    def set(self, fmu, values, fail):
        """Set the values (rounded or thresholded for their types, see the module); ``fail``
        as for `get`."""
        values = np.asarray(values, dtype=float).reshape(-1)
        for accessor, (refs, where, members, sizes) in self._groups.items():
            chosen = values[where]
            if accessor == "Boolean":
                converted = [bool(v > 0.5) for v in chosen]
            elif (bounds := _range(accessor)) is not None:
                converted = self._integers(chosen, bounds, members, accessor)
            else:
                converted = [float(v) for v in chosen]
            call = getattr(fmu, "set" + accessor)
            try:
                call(refs, converted)
            except Exception as exc:
                ends = np.cumsum(sizes)
                alone = [([r], converted[e - n : e])
                         for r, n, e in zip(refs, sizes, ends, strict=True)]  # fmt: skip
                culprit = _culprit(call, members, alone)
                raise fail(self._function("Set", accessor), culprit or members, exc,
                           call) from exc  # fmt: skip

    def _integers(self, chosen, bounds, members, accessor):
        rounded = np.rint(chosen)
        bad = ~np.isfinite(rounded) | (rounded < bounds[0]) | (rounded > bounds[1])
        if bad.any():
            labels = [lbl for v in members for lbl in flat_labels(v)]
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{labels[i]} is an {accessor} signal in [{bounds[0]}, "
                             f"{bounds[1]}]; got {chosen[i]:g}")  # fmt: skip
        return [int(v) for v in rounded]


def _culprit(call, members, arguments):
    """The first of ``members`` for which ``call(*arguments[k])`` fails, or None: where
    each alone passes, or where every one fails (an FMU in its error state after the
    first failure refuses every later call, so the first would be blamed wrongly)."""
    failing = []
    for variable, args in zip(members, arguments, strict=True):
        try:
            call(*args)
        except Exception:  # noqa: BLE001 - any failure names the variable
            failing.append(variable)
    if not failing or (len(failing) == len(members) > 1):
        return None
    return failing[0]
