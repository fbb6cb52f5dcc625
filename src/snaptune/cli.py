"""Command-line interface: argument parsing over the Python API, nothing more.

Every command reports a bad input as one line ``error: …`` on stderr and exits with
status 2; outputs are written atomically, so a failed command leaves no partial file.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer

from . import __version__
from .config import ConfigError, provenance
from .io import MeshReadError, read_vtu, write_vtu

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="snaptune: simulation-ready volumetric meshes of the aortic root from cardiac CTA.",
)

#: exceptions that mean "the user's input is wrong" and deserve one clear line
USER_ERRORS = (ConfigError, MeshReadError, ValueError, FileNotFoundError)


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"snaptune {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
) -> None:
    """snaptune command line."""


@app.command()
def mesh(
    image: Path = typer.Argument(..., metavar="IMAGE", help="CT: NIfTI, NRRD, MHA or a DICOM series folder."),
    out: Path = typer.Option(..., "--out", help="Output folder (mesh.vtu, mesh.inp, surfaces/, summary.json)."),
    method: str = typer.Option("snap", help="snap (snap-and-tune follows)."),
    model: Optional[Path] = typer.Option(None, "--model", help="Snap model: a training run folder or a model.pt (default: shipped snap-vol)."),
    center: Optional[tuple[float, float, float]] = typer.Option(None, "--center", help="Crop centre X Y Z (world mm, LPS); default: found automatically."),
    locator: Optional[Path] = typer.Option(None, "--locator", help="Locator model (default: the shipped one)."),
    device: str = typer.Option("cpu", help="cpu or cuda."),
) -> None:
    """Mesh the aortic root of a CT scan."""
    from .pipeline import mesh_ct

    try:
        summary = mesh_ct(image, out, method=method, model=model, centre_mm=center, device=device, locator=locator)
    except USER_ERRORS as err:
        _fail(str(err))
    q = summary["quality"]["all"]
    c = ", ".join(f"{v:.1f}" for v in summary["crop_centre_mm"])
    typer.echo(f"root at ({c}) mm [{summary['roi']['source']}]; wrote {out}/mesh.vtu and mesh.inp in {summary['timings']['total']:.1f} s ({q['inverted']} inverted cells)")


@app.command()
def locate(
    image: Path = typer.Argument(..., metavar="IMAGE", help="CT: NIfTI, NRRD, MHA or a DICOM series folder."),
    locator: Optional[Path] = typer.Option(None, "--locator", help="Locator model (default: the shipped one)."),
) -> None:
    """Find the aortic root: print its centre (world mm, LPS) and the locator's confidence as JSON."""
    from .io.image import read_image
    from .locate import load_locator, locate_root
    from .pipeline import check_ct

    try:
        ct, grid = read_image(image)
        check_ct(ct, grid.spacing)
        found = locate_root(ct, grid, load_locator(locator))
    except USER_ERRORS as err:
        _fail(str(err))
    typer.echo(json.dumps(found.as_dict()))


@app.command()
def template(
    out: Path = typer.Option(..., "--out", help="Output mesh (.vtu); a .vtu.json sidecar is written beside it."),
    variant: Optional[str] = typer.Option(None, help="tricuspid or bicuspid (default: tricuspid)."),
    resolution: Optional[str] = typer.Option(None, help="coarse, standard or fine (default: standard)."),
    config: Optional[Path] = typer.Option(None, "--config", help="YAML/JSON file of template parameters (mm, degrees)."),
) -> None:
    """Build the parametric hexahedral aortic-root template."""
    from .evaluate import quality_report
    from .template import TemplateParams, build_template

    try:
        if out.suffix != ".vtu":
            raise ValueError(f"template output must be a .vtu file, got {out.name!r}")
        overrides = {"variant": variant, "resolution": resolution}
        if config is not None:
            params = TemplateParams.from_file(config, **overrides)
        else:
            params = TemplateParams.create(**{k: v for k, v in overrides.items() if v is not None})
        mesh = build_template(params)
        write_vtu(mesh, out, provenance(params, command="template"))
    except USER_ERRORS as err:
        _fail(str(err))
    q = quality_report(mesh)["all"]
    typer.echo(
        f"wrote {out} ({mesh.n_points} nodes, {mesh.n_cells} hexahedra, parts: {', '.join(mesh.component_names)}; "
        f"scaled Jacobian mean {q['scaled_jacobian_mean']:.3f} min {q['scaled_jacobian_min']:.3f}, "
        f"{q['inverted']} inverted)"
    )


@app.command()
def quality(
    mesh_path: Path = typer.Argument(..., metavar="MESH", help="Mesh (.vtu) to assess."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
) -> None:
    """Print element quality per component: scaled Jacobian, inverted cells, skew, thickness."""
    from .evaluate import format_report, quality_report

    try:
        report = quality_report(read_vtu(mesh_path))
    except USER_ERRORS as err:
        _fail(str(err))
    typer.echo(json.dumps(report, indent=2) if as_json else format_report(report))


@app.command()
def export(
    mesh_path: Path = typer.Argument(..., metavar="MESH", help="Mesh (.vtu) to export."),
    fmt: str = typer.Option(..., "--format", help="inp, vtu, stl, obj, ply or usd."),
    out: Path = typer.Option(..., "--out", help="Output file (a folder for stl/obj/ply: one file per part)."),
    hex_element: Optional[str] = typer.Option(None, help="Abaqus hex element for inp: C3D8 (default), C3D8I or C3D8R."),
    config: Optional[Path] = typer.Option(None, "--config", help="YAML/JSON export config (element type, materials)."),
) -> None:
    """Export a mesh for solvers (inp), viewers (vtu) and graphics engines (stl/obj/ply/usd)."""
    from .export import ExportConfig, export_mesh

    try:
        overrides = {"hex_element": hex_element}
        cfg = ExportConfig.from_file(config, **overrides) if config else ExportConfig.create(**{k: v for k, v in overrides.items() if v})
        mesh = read_vtu(mesh_path)
        written = export_mesh(mesh, fmt.lower(), out, cfg, provenance(cfg, command="export", source=str(mesh_path)))
    except USER_ERRORS as err:
        _fail(str(err))
    for path in written:
        typer.echo(f"wrote {path}")


@app.command()
def simulate(
    mesh_path: Path = typer.Argument(..., metavar="MESH", help="Template-topology mesh (.vtu)."),
    out: Path = typer.Option(..., "--out", help="Folder for the CalculiX job (inp, dat, frd, log)."),
    pressure: float = typer.Option(10.0, help="Pressure on the leaflets' ventricular side (mmHg)."),
    linear: bool = typer.Option(False, "--linear", help="Small-strain step instead of NLGEOM."),
) -> None:
    """Valve-opening check in CalculiX: fixed rings, pressure on the leaflets."""
    from .simulate import SimulationError, run_valve_opening

    try:
        result = run_valve_opening(read_vtu(mesh_path), out, pressure_mmhg=pressure, nlgeom=not linear)
    except (*USER_ERRORS, SimulationError) as err:
        _fail(str(err))
    typer.echo(f"CalculiX finished: max displacement {result.max_displacement:.4f} mm; results in {result.frd}")


@app.command()
def phantom(
    out: Path = typer.Option(..., "--out", help="Dataset folder; one case_<i> folder per case is written into it."),
    n: int = typer.Option(..., "--n", help="Number of cases."),
    seed: int = typer.Option(0, "--seed", help="Seed of the run; case i draws from (seed, i)."),
    difficulty: str = typer.Option("standard", help="easy, standard or hard (deep sinuses, billowing leaflets)."),
    calcium: str = typer.Option("mild", help="none, mild or heavy calcium nodules."),
    workers: int = typer.Option(1, "--workers", help="Processes generating cases in parallel."),
    config: Optional[Path] = typer.Option(None, "--config", help="YAML/JSON phantom config (spacing, FOV, pose ranges)."),
) -> None:
    """Generate synthetic cardiac CTA phantoms with ground truth (docs/data-format.md)."""
    from .phantom import PhantomConfig, generate

    try:
        overrides = {"difficulty": difficulty, "calcium": calcium}
        cfg = PhantomConfig.from_file(config, **overrides) if config else PhantomConfig.create(**overrides)
        paths = generate(out, n, seed, cfg, workers=workers)
    except USER_ERRORS as err:
        _fail(str(err))
    typer.echo(f"wrote {len(paths)} case(s) to {out}")


@app.command()
def train(
    config: Path = typer.Argument(..., metavar="CONFIG.yaml", help="Training config (configs/cpu.yaml, configs/paper.yaml)."),
    data: Path = typer.Option(..., "--data", help="Dataset folder (docs/data-format.md)."),
    out: Path = typer.Option(..., "--out", help="Run folder: config.json, log.csv, last.pt, best.pt."),
    resume: bool = typer.Option(False, "--resume", help="Continue from RUN_DIR/last.pt at the same step."),
    max_steps: Optional[int] = typer.Option(None, "--max-steps", help="Stop after this many steps in total."),
    device: str = typer.Option("cpu", help="cpu or cuda (under torchrun: one GPU per process)."),
) -> None:
    """Train the snap network (modes vol, smooth, surface); several GPUs: torchrun --nproc_per_node N."""
    from .snap.config import TrainConfig
    from .snap.train import train as run

    try:
        result = run(TrainConfig.from_file(config), data, out, resume=resume, max_steps=max_steps, device=device)
    except USER_ERRORS as err:
        _fail(str(err))
    typer.echo(f"step {result['step']}: best validation CD {result['best_val_cd_mm']:.3f} mm; checkpoints in {out}")


@app.command("train-locator")
def train_locator(
    data: Path = typer.Option(..., "--data", help="Dataset folder (docs/data-format.md)."),
    out: Path = typer.Option(..., "--out", help="Run folder: config.json, log.csv, tb/, last.pt, best.pt."),
    config: Optional[Path] = typer.Option(None, "--config", help="LocatorConfig YAML (defaults otherwise)."),
    resume: bool = typer.Option(False, "--resume", help="Continue from RUN_DIR/last.pt."),
    max_steps: Optional[int] = typer.Option(None, "--max-steps", help="Stop after this many steps in total."),
) -> None:
    """Train the locator (automatic region of interest) on a labelled dataset."""
    from .locate.config import LocatorConfig
    from .locate.train import train_locator as run

    try:
        cfg = LocatorConfig.from_file(config) if config else LocatorConfig()
        result = run(cfg, data, out, resume=resume, max_steps=max_steps)
    except USER_ERRORS as err:
        _fail(str(err))
    typer.echo(f"step {result['step']}: best validation error {result['best_val_error_mm']:.2f} mm; checkpoints in {out}")


@app.command()
def render(
    mesh_path: Path = typer.Argument(..., metavar="MESH", help="Mesh (.vtu) to draw."),
    out: Path = typer.Option(..., "--out", help="Output picture (.png)."),
    title: str = typer.Option("", help="Title of the first view."),
) -> None:
    """Draw the model: outside view, the valve from the aorta, and a section through the axis."""
    from .report import render_overview

    try:
        if out.suffix.lower() != ".png":
            raise ValueError(f"render writes a PNG picture; give a .png path, not {out.name!r}")
        render_overview(read_vtu(mesh_path), out, title or mesh_path.name)
    except USER_ERRORS as err:
        _fail(str(err))
    typer.echo(f"wrote {out}")


def run() -> None:  # console-script entry point
    try:
        app()
    except KeyboardInterrupt:
        sys.exit(130)


if __name__ == "__main__":
    run()
