"""The FMI side of an exported FMU: a pythonfmu ``Fmi2Slave`` over :class:`FmuRuntime`.

This file *is* the script inside every FMU (``resources/auxhil_fmu_slave.py``,
copied by :func:`auxhil.fmu.build.export`); auxhil itself never imports it.
pythonfmu 0.7.0 needs the slave class defined in that script and derived
from ``Fmi2Slave`` directly: with the class imported from elsewhere or an
intermediate base class, the second instance in one process fails or
crashes, so the script is the whole slave rather than a subclass of one.
It needs the ``fmu`` extra (pythonfmu) and auxhil in the importing Python.

The slave reads ``resources/auxhil_fmu.json`` (its variables) when it is
instantiated; the parameters' values are taken in
``fmi2ExitInitializationMode``: the ones an importer changed become dotted
overrides of ``resources/auxhil_config.yaml``, checked as ``--set`` checks
them, and the model is built once.  A refused parameter, step or time is
logged as one line with status error, and the call fails.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import ScalarVariable

try:
    from auxhil import __version__
    from auxhil.config import load_config
    from auxhil.errors import AuxhilError
    from auxhil.fmu.runtime import FmuRuntime
    from auxhil.fmu.spec import CONFIG_FILE, SPEC_FILE, FmuSpec, FmuVariable
except ImportError as err:  # inside an FMU: the importing Python has no auxhil
    raise ImportError(
        f"expected the Python package auxhil in the Python that runs this FMU, but got {err}: "
        "pip install 'auxhil[fmu]' (the exporter's version, in the FMU's resources/auxhil_fmu.json) into it"
    ) from err

#: FMI 2.0 unit definitions of the signal tables' units: name -> (factor to SI, SI base-unit exponents)
UNITS: dict[str, tuple[float, dict[str, int]]] = {
    "s": (1.0, {"s": 1}),
    "rpm": (2.0 * 3.141592653589793 / 60.0, {"rad": 1, "s": -1}),
    "Nm": (1.0, {"kg": 1, "m": 2, "s": -2}),
    "W": (1.0, {"kg": 1, "m": 2, "s": -3}),
    "V": (1.0, {"kg": 1, "m": 2, "s": -3, "A": -1}),
    "A": (1.0, {"A": 1}),
    "deg": (3.141592653589793 / 180.0, {"rad": 1}),
    "kg/s": (1.0, {"kg": 1, "s": -1}),
    "bar": (1.0e5, {"kg": 1, "m": -1, "s": -2}),
    "L/min": (1.0e-3 / 60.0, {"m": 3, "s": -1}),
    "0..1": (1.0, {}),
    "0/1": (1.0, {}),
    "count": (1.0, {}),
    "C": (1.0, {"K": 1}),
}

#: offsets of the units that have one (value in SI = factor x value + offset)
UNIT_OFFSETS: dict[str, float] = {"C": 273.15}


def _xml_double(value: float) -> str:
    """A double as xs:double writes it: ``INF``/``-INF``, else 17 significant digits (round trip)."""
    if value == float("inf"):
        return "INF"
    if value == float("-inf"):
        return "-INF"
    return repr(float(value))


class _RealWithUnit(Real):
    """pythonfmu's Real plus the unit and the physical range in the model description."""

    def __init__(self, var: FmuVariable, **kwargs: Any) -> None:
        super().__init__(var.name, **kwargs)
        self._var = var

    def to_xml(self) -> Element:
        node: Element = super().to_xml()
        real = node.find("Real")
        assert real is not None
        var = self._var
        if var.unit:
            real.set("unit", var.unit)
        if var.minimum is not None:
            real.set("min", _xml_double(var.minimum))
        if var.maximum is not None:
            real.set("max", _xml_double(var.maximum))
        if "start" in real.attrib and self.start is not None:
            real.set("start", _xml_double(self.start))
        return node


class AuxhilSlave(Fmi2Slave):
    """One auxhil target as an FMI 2.0 co-simulation slave."""

    author = "auxhil developers"
    license = "MIT"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._dir = Path(self.resources)
        self.spec = FmuSpec.read(self._dir / SPEC_FILE)
        spec = self.spec
        self.modelName = spec.model_name
        self.description = spec.description
        self.version = spec.auxhil_version
        self.default_experiment = DefaultExperiment(start_time=0.0, step_size=spec.step_s)
        self.runtime: FmuRuntime | None = None
        self._u: dict[str, float] = {v.name: float(v.start or 0.0) for v in spec.inputs}
        self._y: dict[str, float] = {v.name: 0.0 for v in spec.outputs}
        self._p: dict[str, float | int] = {v.name: v.start for v in spec.parameters if v.start is not None}
        self._faults: dict[str, float | int | bool] = {v.name: v.start or 0 for v in spec.faults}
        for v in spec.inputs:
            self._register(v, self._u, Fmi2Causality.input, Fmi2Variability.continuous)
        for v in spec.faults:
            self._register(v, self._faults, Fmi2Causality.input, Fmi2Variability.discrete)
        for v in spec.outputs:
            self._register(v, self._y, Fmi2Causality.output, Fmi2Variability.continuous, settable=False)
        for v in spec.parameters:
            self._register(v, self._p, Fmi2Causality.parameter, Fmi2Variability.fixed)
        if spec.auxhil_version != __version__:
            self.log(
                f"auxhil: expected version {spec.auxhil_version} (the exporter's), but the importing Python "
                f"has {__version__}; results may differ from the exporter's",
                Fmi2Status.warning,
            )

    def _register(
        self,
        var: FmuVariable,
        store: dict[str, Any],
        causality: Any,
        variability: Any,
        settable: bool = True,
    ) -> None:
        name = var.name
        getter: Callable[[], Any] = lambda: store[name]  # noqa: E731
        setter: Callable[[Any], None] | None = None
        if settable:
            def setter(value: Any) -> None:
                store[name] = value
        kwargs: dict[str, Any] = {
            "causality": causality, "variability": variability, "description": var.description,
            "getter": getter, "setter": setter,
        }
        scalar: ScalarVariable
        if var.kind == "Real":
            scalar = _RealWithUnit(var, **kwargs)
        elif var.kind == "Integer":
            scalar = Integer(name, **kwargs)
        else:
            scalar = Boolean(name, **kwargs)
        self.register_variable(scalar, nested=False)

    # -- model description ---------------------------------------------------

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's model description plus the UnitDefinitions the variables refer to."""
        root: Element = super().to_xml(model_options or {})
        used = sorted({v.unit for v in (*self.spec.inputs, *self.spec.outputs) if v.unit})
        undefined = [u for u in used if u not in UNITS]
        if undefined:
            raise AuxhilError(f"units: expected units with FMI definitions, but got {', '.join(undefined)}")
        defs = Element("UnitDefinitions")
        for name in used:
            factor, exponents = UNITS[name]
            unit = SubElement(defs, "Unit", {"name": name})
            base = {k: str(e) for k, e in exponents.items()}
            if factor != 1.0:
                base["factor"] = repr(factor)
            if name in UNIT_OFFSETS:
                base["offset"] = repr(UNIT_OFFSETS[name])
            SubElement(unit, "BaseUnit", base)
        # FMI 2.0 order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, ...
        cosim = root.find("CoSimulation")
        index = list(root).index(cosim) + 1 if cosim is not None else 0
        root.insert(index, defs)
        # the outputs are calculated in initialization mode: FMI 2.0 lists them as initial unknowns too
        structure = root.find("ModelStructure")
        listed = structure.find("Outputs") if structure is not None else None
        if structure is not None and listed is not None:
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in listed:
                SubElement(initial, "Unknown", {"index": unknown.attrib["index"]})
        return root

    # -- FMI calls -----------------------------------------------------------

    def exit_initialization_mode(self) -> None:
        starts = {v.name: v.start for v in self.spec.parameters}
        overrides = {name: value for name, value in self._p.items() if value != starts[name]}
        try:
            config = load_config(self._dir / CONFIG_FILE, overrides)
            self.runtime = FmuRuntime(self.spec, config)
        except AuxhilError as err:
            self.log(str(err), Fmi2Status.error)
            raise
        self.runtime.inputs.update(self._u)
        self._y.update(self.runtime.outputs)

    def do_step(self, current_time: float, step_size: float) -> bool:
        runtime = self.runtime
        if runtime is None:
            self.log("doStep: expected an initialized FMU, but fmi2ExitInitializationMode was not called",
                     Fmi2Status.error)
            return False
        try:
            self._y.update(runtime.step(current_time, step_size, self._u, self._faults))
        except AuxhilError as err:
            self.log(str(err), Fmi2Status.error)
            return False
        return True
