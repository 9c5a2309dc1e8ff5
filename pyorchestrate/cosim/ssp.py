"""SSP 1.0 files: read and write `.ssd` system structure descriptions and `.ssv` parameter sets.

Only what a flat system of FMUs needs: one System with Components (name, source, Connectors,
ParameterBindings to .ssv files or inline), Connections (startElement/startConnector →
endElement/endConnector) and a DefaultExperiment. Files written here validate against the SSP 1.0 XSDs
that FMPy ships, and `fmpy.ssp.ssd.read_ssd` reads them (see `pack_ssp`). Malformed input raises
UserError naming the file and the element.
"""

from __future__ import annotations

import math
import os
import shutil
import weakref
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

import pyorchestrate.limits as limits
from pyorchestrate.errors import UserError
from pyorchestrate.outdir import owned_tempdir

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSV_TYPE = "application/x-ssp-parameter-set"
CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter", "inout", "unspecified")


#: the SSP annotation that marks an input connector optional: a unit swapped in without this input is
#: accepted and the connections feeding it are dropped (a sensor signal only some units use)
OPTIONAL_INPUT = "org.pyorchestrate.optional-input"


@dataclass
class SsdConnector:
    name: str
    kind: str
    #: an input a replacement unit may lack (written as the OPTIONAL_INPUT annotation)
    optional: bool = False


def connector_kinds(connections: Iterable, unit: str) -> dict[str, str]:
    """{connector: "input" | "output"} of `unit`, from the connections that end or start at it (in order)."""
    kinds: dict[str, str] = {}
    for c in connections:
        if c.end_element == unit:
            kinds.setdefault(c.end_connector, "input")
        if c.start_element == unit:
            kinds.setdefault(c.start_connector, "output")
    return kinds


@dataclass
class SsdBinding:
    """A ParameterBinding: values from an .ssv file (`source`, relative to the .ssd) or inline."""

    source: str | None = None
    values: dict[str, float] = field(default_factory=dict)  # filled on read (from the file or inline)
    prefix: str = ""


@dataclass
class SsdComponent:
    name: str
    source: str
    type: str = FMU_TYPE
    connectors: list[SsdConnector] = field(default_factory=list)
    bindings: list[SsdBinding] = field(default_factory=list)


@dataclass(frozen=True)
class SsdConnection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str


@dataclass
class Ssd:
    """A flat SSP system: what `read_ssd` returns and `write_ssd` writes."""

    name: str
    components: list[SsdComponent] = field(default_factory=list)
    connections: list[SsdConnection] = field(default_factory=list)
    start_time: float | None = None
    stop_time: float | None = None
    description: str | None = None
    #: the system's own annotations (SSP <Annotations> of the .ssd): type -> the attributes of its element,
    #: e.g. {"org.pyorchestrate.gait": {"speed": "3.0"}}; the core keeps them and knows none of them
    annotations: dict[str, dict[str, str]] = field(default_factory=dict)


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


#: entities are never resolved and nothing is fetched, whatever lxml's defaults (a file:///dev/zero entity
#: in an .ssd must not be read)
_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)


def _parse(path: Path, what: str) -> etree._Element:
    if not path.is_file():
        raise UserError(f"{path}: {what} file not found")
    try:
        return etree.parse(str(path), _PARSER).getroot()
    except etree.XMLSyntaxError as exc:
        msg = " ".join(str(exc.msg).split())  # libxml2's messages may hold a newline
        raise UserError(f"{path}: malformed XML ({msg}, line {exc.lineno})") from None


def _req(el: etree._Element, attr: str, path: Path) -> str:
    v = el.get(attr)
    if v is None or v == "":
        tag = etree.QName(el).localname
        raise UserError(f"{path}: line {el.sourceline}: <{tag}> needs a '{attr}' attribute")
    return v


def parse_value(text: str, where: str) -> float:
    """A finite float from file or user text, or a one-line UserError naming `where`."""
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise UserError(f"{where}: value {text!r} is not a number") from None
    if not math.isfinite(v):
        raise UserError(f"{where}: value {text!r} is not finite")
    return v


def _float(text: str, path: Path, what: str) -> float:
    return parse_value(text, f"{path}: {what}")


# ------------------------------------------------------------------------------------------------ ssv
def _parameter_set(root: etree._Element, path: Path) -> dict[str, float]:
    if root.tag != _q("ssv", "ParameterSet"):
        raise UserError(
            f"{path}: expected an ssv:ParameterSet element, found <{etree.QName(root).localname}>"
        )
    values: dict[str, float] = {}
    for p in root.findall("ssv:Parameters/ssv:Parameter", NS):
        name = _req(p, "name", path)
        if name in values:
            raise UserError(
                f"{path}: line {p.sourceline}: parameter {limits.clip(name, 200)!r} is given twice "
                "(expected one value per parameter)"
            )
        typed = None
        for t in ("Real", "Integer", "Boolean"):
            typed = p.find(f"ssv:{t}", NS)
            if typed is not None:
                break
        if typed is None:
            raise UserError(
                f"{path}: parameter '{name}' has no Real/Integer/Boolean value (other types unsupported)"
            )
        raw = _req(typed, "value", path)
        if etree.QName(typed).localname == "Boolean":
            word = raw.strip().lower()
            if word not in ("true", "false", "1", "0"):
                raise UserError(
                    f"{path}: parameter '{name}': Boolean value {raw!r} is not true, false, 1 or 0"
                )
            values[name] = 1.0 if word in ("true", "1") else 0.0
        else:
            values[name] = _float(raw, path, f"parameter '{name}'")
    return values


def read_ssv(path: str | os.PathLike) -> dict[str, float]:
    """Parameter name → value from an .ssv file (Real, Integer and Boolean parameters)."""
    path = Path(path)
    return _parameter_set(_parse(path, "parameter set (.ssv)"), path)


def _ssv_element(name: str, values: dict[str, float]) -> etree._Element:
    root = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"]}, version="1.0", name=name)
    params = etree.SubElement(root, _q("ssv", "Parameters"))
    for k, v in values.items():
        p = etree.SubElement(params, _q("ssv", "Parameter"), name=k)
        etree.SubElement(p, _q("ssv", "Real"), value=repr(float(v)))
    return root


def write_ssv(path: str | os.PathLike, values: dict[str, float], name: str | None = None) -> None:
    """Write an SSP 1.0 parameter set of Real values."""
    path = Path(path)
    root = _ssv_element(name or path.stem, values)
    etree.ElementTree(root).write(str(path), xml_declaration=True, encoding="UTF-8", pretty_print=True)


# ------------------------------------------------------------------------------------------------ ssd
def read_ssd(path: str | os.PathLike) -> Ssd:
    """Parse an .ssd (flat system of FMU components); .ssv bindings are read relative to its folder."""
    path = Path(path)
    root = _parse(path, "system structure (.ssd)")
    if root.tag != _q("ssd", "SystemStructureDescription"):
        raise UserError(
            f"{path}: expected an ssd:SystemStructureDescription root element (SSP 1.0), "
            f"found <{etree.QName(root).localname}>"
        )
    system = root.find("ssd:System", NS)
    if system is None:
        raise UserError(f"{path}: no <ssd:System> element")
    ssd = Ssd(name=_req(root, "name", path), description=system.get("description"))
    seen = set()
    for el in system.findall("ssd:Elements/*", NS):
        tag = etree.QName(el).localname
        if tag != "Component":
            raise UserError(
                f"{path}: line {el.sourceline}: <{tag}> elements are not supported (flat systems only)"
            )
        name = _req(el, "name", path)
        if name in seen:
            raise UserError(f"{path}: component name '{name}' used twice")
        if "." in name:
            raise UserError(f"{path}: component name '{name}' must not contain '.'")
        seen.add(name)
        comp = SsdComponent(name=name, source=_req(el, "source", path), type=el.get("type", FMU_TYPE))
        if comp.type != FMU_TYPE:
            raise UserError(
                f"{path}: component '{name}' has type '{comp.type}', only FMUs ({FMU_TYPE}) are supported"
            )
        for c in el.findall("ssd:Connectors/ssd:Connector", NS):
            kind = _req(c, "kind", path)
            if kind not in CONNECTOR_KINDS:
                raise UserError(f"{path}: connector '{c.get('name')}' of '{name}' has kind '{kind}'")
            notes = c.findall("ssd:Annotations/ssc:Annotation", NS)
            optional = any(a.get("type") == OPTIONAL_INPUT for a in notes)
            comp.connectors.append(SsdConnector(_req(c, "name", path), kind, optional))
        for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            src, prefix = b.get("source"), b.get("prefix", "")
            btype = b.get("type", SSV_TYPE)
            if btype != SSV_TYPE:
                raise UserError(
                    f"{path}: parameter binding of '{name}' has type '{btype}', expected {SSV_TYPE}"
                )
            if b.find("ssd:ParameterMapping", NS) is not None:
                raise UserError(f"{path}: parameter mappings (component '{name}') are not supported")
            binding = SsdBinding(source=src, prefix=prefix)
            if src:
                binding.values = read_ssv(path.parent / src)
            inline = b.find("ssd:ParameterValues/ssv:ParameterSet", NS)
            if inline is not None:
                binding.values.update(_parameter_set(inline, path))
            if prefix:
                binding.values = {
                    k[len(prefix) :]: v for k, v in binding.values.items() if k.startswith(prefix)
                }
                binding.prefix = ""  # stored unprefixed; written back without a prefix (same meaning)
            comp.bindings.append(binding)
        ssd.components.append(comp)
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        se, ee = c.get("startElement"), c.get("endElement")
        if not se or not ee:
            raise UserError(
                f"{path}: line {c.sourceline}: connection without startElement/endElement (system-level connectors "
                "are not supported)"
            )
        ssd.connections.append(
            SsdConnection(se, _req(c, "startConnector", path), ee, _req(c, "endConnector", path))
        )
    exp = root.find("ssd:DefaultExperiment", NS)
    if exp is not None:
        if exp.get("startTime") is not None:
            ssd.start_time = _float(exp.get("startTime"), path, "DefaultExperiment startTime")
        if exp.get("stopTime") is not None:
            ssd.stop_time = _float(exp.get("stopTime"), path, "DefaultExperiment stopTime")
    for a in root.findall("ssd:Annotations/ssc:Annotation", NS):
        content = next(iter(a), None)
        ssd.annotations[_req(a, "type", path)] = dict(content.attrib) if content is not None else {}
    return ssd


def ssd_element(ssd: Ssd, inline_values: bool = False) -> etree._Element:
    """The XML tree of an Ssd. Bindings with a source are written as references unless inline_values."""
    root = etree.Element(
        _q("ssd", "SystemStructureDescription"),
        nsmap={"ssd": NS["ssd"], "ssc": NS["ssc"], "ssv": NS["ssv"]},
        version="1.0",
        name=ssd.name,
    )
    sys_attrs = {"name": ssd.name}
    if ssd.description:
        sys_attrs["description"] = ssd.description
    system = etree.SubElement(root, _q("ssd", "System"), **sys_attrs)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    for comp in ssd.components:
        el = etree.SubElement(
            elements, _q("ssd", "Component"), name=comp.name, type=comp.type, source=comp.source
        )
        if comp.connectors:
            cons = etree.SubElement(el, _q("ssd", "Connectors"))
            for c in comp.connectors:
                ce = etree.SubElement(cons, _q("ssd", "Connector"), name=c.name, kind=c.kind)
                etree.SubElement(ce, _q("ssc", "Real"))
                if c.optional:
                    notes = etree.SubElement(ce, _q("ssd", "Annotations"))
                    etree.SubElement(notes, _q("ssc", "Annotation"), type=OPTIONAL_INPUT)
        if comp.bindings:
            pbs = etree.SubElement(el, _q("ssd", "ParameterBindings"))
            for b in comp.bindings:
                attrs = {"type": SSV_TYPE}
                if b.prefix:
                    attrs["prefix"] = b.prefix
                if b.source and not inline_values:
                    etree.SubElement(pbs, _q("ssd", "ParameterBinding"), source=b.source, **attrs)
                else:
                    pb = etree.SubElement(pbs, _q("ssd", "ParameterBinding"), **attrs)
                    pv = etree.SubElement(pb, _q("ssd", "ParameterValues"))
                    pv.append(_ssv_element(f"{comp.name}_parameters", b.values))
    if ssd.connections:
        conns = etree.SubElement(system, _q("ssd", "Connections"))
        for c in ssd.connections:
            etree.SubElement(
                conns,
                _q("ssd", "Connection"),
                startElement=c.start_element,
                startConnector=c.start_connector,
                endElement=c.end_element,
                endConnector=c.end_connector,
            )
    if ssd.start_time is not None or ssd.stop_time is not None:
        attrs = {}
        if ssd.start_time is not None:
            attrs["startTime"] = repr(float(ssd.start_time))
        if ssd.stop_time is not None:
            attrs["stopTime"] = repr(float(ssd.stop_time))
        etree.SubElement(root, _q("ssd", "DefaultExperiment"), **attrs)
    if ssd.annotations:
        notes = etree.SubElement(root, _q("ssd", "Annotations"))
        for kind, values in ssd.annotations.items():
            note = etree.SubElement(notes, _q("ssc", "Annotation"), type=kind)
            etree.SubElement(note, kind.rpartition(".")[2], **values)
    return root


def write_ssd(ssd: Ssd, path: str | os.PathLike, *, write_ssv_files: bool = True) -> None:
    """Write the .ssd and (by default) each binding's .ssv file next to it (paths relative to the .ssd)."""
    path = Path(path)
    if write_ssv_files:
        for comp in ssd.components:
            for b in comp.bindings:
                if b.source:
                    write_ssv(path.parent / b.source, b.values, name=Path(b.source).stem)
    etree.ElementTree(ssd_element(ssd)).write(
        str(path), xml_declaration=True, encoding="UTF-8", pretty_print=True
    )


def validate(path: str | os.PathLike) -> list[str]:
    """Problems reported by the SSP 1.0 XSD (FMPy's copy) for an .ssd or .ssv file; [] when valid."""
    import fmpy.ssp

    path = Path(path)
    schema_dir = Path(fmpy.ssp.__file__).parent / "schema"
    root = _parse(path, "SSP")
    xsd = (
        "SystemStructureParameterValues.xsd"
        if root.tag == _q("ssv", "ParameterSet")
        else "SystemStructureDescription.xsd"
    )
    schema = etree.XMLSchema(file=str(schema_dir / xsd))
    if schema.validate(root):
        return []
    return [f"{path}: line {e.line}: {e.message}" for e in schema.error_log]


def pack_ssp(ssd_path: str | os.PathLike, ssp_path: str | os.PathLike, *, include_fmus: bool = True) -> None:
    """Zip an .ssd into an .ssp (SystemStructure.ssd + resources/) that FMPy's and OMSimulator's SSP
    readers open: FMUs are copied to resources/<name>.fmu and sources rewritten; .ssv files go along."""
    ssd_path = Path(ssd_path)
    ssd = read_ssd(ssd_path)
    with zipfile.ZipFile(ssp_path, "w", zipfile.ZIP_DEFLATED) as zf:
        for comp in ssd.components:
            fmu = (ssd_path.parent / comp.source).resolve()
            if include_fmus:
                if not fmu.is_file():
                    raise UserError(f"{ssd_path}: component '{comp.name}': FMU {fmu} not found")
                arc = f"resources/{fmu.name}"
                if arc not in zf.namelist():
                    zf.write(fmu, arc)
                comp.source = arc
            for b in comp.bindings:
                if b.source:
                    arc = f"resources/{Path(b.source).name}"
                    if arc not in zf.namelist():
                        zf.writestr(
                            arc,
                            etree.tostring(
                                _ssv_element(Path(b.source).stem, b.values),
                                xml_declaration=True,
                                encoding="UTF-8",
                                pretty_print=True,
                            ),
                        )
                    b.source = arc
        xml = etree.tostring(ssd_element(ssd), xml_declaration=True, encoding="UTF-8", pretty_print=True)
        zf.writestr("SystemStructure.ssd", xml)


# ------------------------------------------------------------------------------------------------ ssp
SSP_ROOT = "SystemStructure.ssd"
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


class UnpackedSsp:
    """A temporary folder holding an unpacked .ssp. The process that unpacked it removes it when this object
    is garbage collected or at exit; copies (deepcopy shares the object, pickle sends a non-owning handle to
    worker processes) never remove it."""

    def __init__(self, path: str | os.PathLike, owner: bool = True):
        self.path = Path(path)
        self._finalizer = weakref.finalize(self, shutil.rmtree, str(self.path), True) if owner else None

    def cleanup(self) -> None:
        if self._finalizer is not None:
            self._finalizer()

    def __deepcopy__(self, memo):
        return self

    def __copy__(self):
        return self

    def __reduce__(self):
        return (UnpackedSsp, (str(self.path), False))

    def __repr__(self) -> str:
        return f"UnpackedSsp({str(self.path)!r})"


def unpack_ssp(ssp_path: str | os.PathLike) -> UnpackedSsp:
    """Unpack an .ssp archive (SystemStructure.ssd at its root) into a new temporary folder."""
    ssp_path = Path(ssp_path)
    if not ssp_path.is_file():
        raise UserError(f"{ssp_path}: SSP archive (.ssp) not found")
    try:
        zf = zipfile.ZipFile(ssp_path)
    except zipfile.BadZipFile:
        raise UserError(
            f"{ssp_path}: not a zip archive (an .ssp is a zip with SystemStructure.ssd)"
        ) from None
    with zf:
        names = zf.namelist()
        if SSP_ROOT not in names:
            raise UserError(f"{ssp_path}: no {SSP_ROOT} at the archive's root")
        for n in names:
            if n.startswith(("/", "\\")) or ".." in Path(n).parts:
                raise UserError(f"{ssp_path}: member {n!r} points outside the archive")
        limits.check_archive(zf, ssp_path)
        out = UnpackedSsp(owned_tempdir(f"ssp_{ssp_path.stem}"))  # pyorch_PID_ssp_*: swept after a kill -9
        try:
            zf.extractall(out.path)
        except BaseException:
            out.cleanup()
            raise
    return out


def _zip_member(zf: zipfile.ZipFile, arcname: str, data: bytes) -> None:
    info = zipfile.ZipInfo(arcname, date_time=ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    zf.writestr(info, data)


def _xml(root: etree._Element) -> bytes:
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def write_ssp(ssd: Ssd, fmus: dict[str, Path], ssp_path: str | os.PathLike) -> None:
    """A self-contained .ssp: SystemStructure.ssd, each component's FMU as resources/<file>.fmu and each
    parameter binding's values as resources/<name>.ssv (referenced by the ParameterBinding's source, so
    SSP tools that apply parameter sets, e.g. OMSimulator, use them). `fmus`: component name -> FMU file.
    Members are written in a fixed order with fixed timestamps; the file is replaced atomically."""
    ssp_path = Path(ssp_path)
    members: dict[str, bytes] = {}
    by_file: dict[Path, str] = {}
    for comp in ssd.components:
        fmu = Path(fmus[comp.name]).resolve()
        if not fmu.is_file():
            raise UserError(f"component '{comp.name}': FMU {fmu} not found (build it: pyorchestrate build)")
        arc = by_file.get(fmu)
        if arc is None:
            arc = f"resources/{fmu.name}"
            k = 2
            while arc in members:  # two different files of the same name
                arc = f"resources/{fmu.stem}_{k}.fmu"
                k += 1
            by_file[fmu] = arc
            members[arc] = fmu.read_bytes()
        comp.source = arc
        for b in comp.bindings:
            if not b.source:
                continue
            arc = f"resources/{Path(b.source).name}"
            members[arc] = _xml(_ssv_element(Path(b.source).stem, b.values))
            b.source = arc
    members[SSP_ROOT] = _xml(ssd_element(ssd))
    ssp_path.parent.mkdir(parents=True, exist_ok=True)
    part = ssp_path.with_name(ssp_path.name + ".part")
    with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as zf:
        for arc in [SSP_ROOT, *sorted(k for k in members if k != SSP_ROOT)]:
            _zip_member(zf, arc, members[arc])
    os.replace(part, ssp_path)
