"""Run one scenario: model + closed loop + recorder → a run directory (Table 4-5 files).

Every scenario (``ahbm.scenarios.*``) supplies the same few hooks — model edits,
initial state and external load, kinematics columns, metrics, plots — and this
module does the rest identically for all of them.
"""
from __future__ import annotations

import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from . import __version__
from .config import Config
from .controller import MuscleController
from .coupling import ClosedLoop, build_model
from .output import RunDir, check_out_dir

STATUS_EXIT = {"ok": 0, "diverged": 3, "interrupted": 130}


class Divergence(RuntimeError):
    pass


@dataclass
class RunResult:
    out: Path
    status: str
    message: str
    metrics: dict
    steps: int
    wall_time_s: float
    tables: dict = field(default_factory=dict)    # name → (columns, array)

    @property
    def exit_code(self) -> int:
        return STATUS_EXIT[self.status]


def versions() -> dict:
    return {"ahbm": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__,
            "python": platform.python_version()}


def _check_finite(m, d, n: int) -> None:
    bad = d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
    for name in ("qpos", "qvel", "ctrl"):
        arr = getattr(d, name)
        if not np.isfinite(arr).all():
            i = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise Divergence(f"{name}[{i}] = {arr[i]} at t = {d.time:.6g} s (step {n})")
    if bad:
        raise Divergence(f"MuJoCo bad-acceleration warning (qacc not finite) at t = {d.time:.6g} s (step {n})")


def run(scenario, cfg: Config, out: Path, force: bool = False, passive: bool = False,
        progress=None, keep_tables: bool = True, plots: bool = True) -> RunResult:
    """Simulate ``scenario`` with ``cfg`` and write the run directory ``out``
    (``plots=False`` skips the figures, for callers that only need the files)."""
    out = Path(out)
    check_out_dir(out, force)
    model = build_model(cfg, edit=lambda spec: scenario.edit_spec(cfg, spec))
    data = mujoco.MjData(model)
    muscles = [model.actuator(a).name for a in range(model.nu)]
    controller = MuscleController(cfg, muscles=muscles, passive=passive)
    load = scenario.prepare(cfg, model, data)          # initial state + external load
    mujoco.mj_forward(model, data)
    loop = ClosedLoop(model, data, controller, cfg, load=load, native=(cfg.delay.mode == "native"))
    if loop.native:
        loop.seed_native_history()

    dt = cfg.simulation.timestep
    n_steps = int(round(cfg.simulation.duration / dt)) + 1
    every = cfg.simulation.output_every
    cnames = controller.controller_names
    rd = RunDir(out)
    try:
        l0 = np.array(data.actuator_length)     # initial length as reference (App. B 1.11.1)
        segments = {
            "time": ["time"],
            "ctrl_var": [f"{c}.{s}" for c in cnames for s in ("y", "yd", "r", "e", "ie", "dedt", "u")],
            "mctrl": muscles, "mexc": muscles, "mact": muscles, "mten": muscles,
            "kin_state": scenario.kinematics_columns(cfg, model)[:scenario.n_state_columns],
            "kin_after": scenario.kinematics_columns(cfg, model)[scenario.n_state_columns:],
        }
        files = {
            "ctrl_var.csv": ["time", "ctrl_var"], "mctrl.csv": ["time", "mctrl"],
            "mexc.csv": ["time", "mexc"], "mact.csv": ["time", "mact"], "mten.csv": ["time", "mten"],
            "mstr.csv": ("mten", lambda L: (L - l0) / l0),          # strain (l − l0)/l0
            "kinematics.csv": ["time", "kin_state", "kin_after"],
        }
        rec = rd.record(segments, files)
        pending: list = []
        counter = [0]
        native = loop.native

        def on_advance(d) -> None:
            k = counter[0]
            counter[0] += 1
            if k % every:
                return
            # The undelayed angles: what the sensors read, except under native delay.
            live = controller.angles_of(loop.read_live_points(d)) if native else controller.y
            pending.append([d.time] + controller.controller_signals(live) + controller.u_m
                           + controller.excitation + controller.activation
                           + d.actuator_length.tolist() + scenario.state_row(model, d, live))

        loop.on_advance = on_advance
        status, message = "ok", ""
        t0 = time.perf_counter()
        n = 0
        try:
            with loop.installed():
                for n in range(n_steps):
                    mujoco.mj_step(model, data)
                    if pending:
                        rec.append(pending.pop() + scenario.after_step_row(model, data))
                    if n % 10 == 0:
                        _check_finite(model, data, n)
                        if progress is not None and n % 2000 == 0:
                            progress(n, n_steps)
                _check_finite(model, data, n)
        except Divergence as e:
            status, message = "diverged", f"simulation diverged: {e}"
        except KeyboardInterrupt:
            status, message = "interrupted", f"interrupted at t = {data.time:.6g} s (step {n})"
        wall = time.perf_counter() - t0
        rd.close_tables()
        arrays = rec.tables()
        metrics = scenario.metrics(cfg, arrays, controller) if len(arrays["kinematics"][1]) > 1 else {}
        summary = {
            "scenario": cfg.scenario,
            "status": status,
            "message": message,
            "config": cfg.to_dict(),
            "passive": passive,
            "delay_used_s": dict(zip(cnames, controller.delay_used)),
            "warnings": list(cfg.warnings),
            "metrics": metrics,
            "steps": loop.steps,
            "wall_time_s": round(wall, 3),
            "us_per_step": round(wall / max(loop.steps, 1) * 1e6, 3),
            "versions": versions(),
        }
        rd.write_json("summary.json", summary)
        if plots and status != "interrupted":
            scenario.plots(cfg, arrays, controller, rd.path("plots/x").parent)
        final = rd.commit()
    except BaseException:
        rd.abandon()
        raise
    return RunResult(final, status, message, metrics, loop.steps, wall,
                     arrays if keep_tables else {})


def default_out(scenario_name: str, cfg: Config, passive: bool) -> Path:
    suffix = "passive" if passive else cfg.delay.mode
    return Path("runs") / f"{scenario_name}-{suffix}"


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def print_report(res: RunResult, stream=sys.stdout) -> None:
    print(f"results in {res.out}", file=stream)
    head = ", ".join(f"{k} = {_fmt(v)}" for k, v in res.metrics.items() if not isinstance(v, dict))
    if head:
        print(head, file=stream)
    print(f"{res.steps} steps in {res.wall_time_s:.2f} s wall "
          f"({res.wall_time_s / max(res.steps, 1) * 1e6:.1f} us/step)", file=stream)

