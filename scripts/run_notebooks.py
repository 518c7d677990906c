#!/usr/bin/env python3
"""Execute the notebooks of examples/notebooks against a telar server of their own.

    TELAR_BIN=target/debug/telar python scripts/run_notebooks.py OUT_DIR

Starts ``telar serve`` (the binary ``$TELAR_BIN``, by default
``target/debug/telar``) on a free loopback port with a fresh temporary data
directory, waits for ``/healthz``, and executes every ``*.ipynb`` of
``examples/notebooks`` with nbclient on a kernel of this interpreter's
environment, with ``TELAR_URL`` set to that server and ``TELAR_NOTEBOOK_OUT``
to OUT_DIR. OUT_DIR receives the executed notebooks and their figures. Each
notebook names the PNG files it writes in its metadata (``telar.figures``);
each must exist after the run and be a real, non-blank PNG. The server is
stopped at the end (its log is copied to OUT_DIR/server.log).

Exits 0 when every notebook ran without a cell error and wrote its figures,
1 otherwise (with the cell's traceback), 2 when the server could not start.
Needs nbclient, nbformat, ipykernel and matplotlib:
``pip install './clients/python[notebooks]'``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = REPO_ROOT / "examples" / "notebooks"
DEFAULT_BIN = REPO_ROOT / "target" / "debug" / "telar"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
KERNEL_NAME = "telar-notebooks-python"
ANSI_ESCAPE = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


class Failure(Exception):
    """A notebook that did not run through, or whose figures are missing or broken."""


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(binary: Path, base: Path) -> tuple[subprocess.Popen[bytes], str, Path]:
    """``telar serve`` on a free port with data in ``base/data``; returns it, its URL and its log."""
    data_dir = base / "data"
    data_dir.mkdir()
    log = base / "server.log"
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    cmd = [str(binary), "serve", "--addr", f"127.0.0.1:{port}", "--data-dir", str(data_dir), "--study-threads", "2"]
    # The server reads its settings from TELAR_* variables too; leave none of the caller's in force.
    env = {k: v for k, v in os.environ.items() if not k.startswith("TELAR_")}
    with log.open("wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env)
    deadline = time.monotonic() + 30
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"telar serve exited with {proc.returncode}:\n{log.read_text(errors='replace')}")
        try:
            with urllib.request.urlopen(url + "/healthz", timeout=1) as answer:
                if answer.status == 200:
                    return proc, url, log
        except (urllib.error.URLError, OSError):
            pass
        if time.monotonic() > deadline:
            proc.kill()
            proc.wait()
            raise RuntimeError(f"telar serve did not answer /healthz within 30 s:\n{log.read_text(errors='replace')}")
        time.sleep(0.1)


def stop_server(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is not None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=5)


def kernel_manager(kernel_dir: Path) -> Any:
    """A kernel manager whose only kernel is ipykernel on this interpreter (not whatever ``python3`` names)."""
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import AsyncKernelManager

    spec_dir = kernel_dir / KERNEL_NAME
    spec_dir.mkdir(parents=True)
    spec = {
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": f"Python ({sys.executable})",
        "language": "python",
    }
    (spec_dir / "kernel.json").write_text(json.dumps(spec))
    specs = KernelSpecManager(kernel_dirs=[str(kernel_dir)], ensure_native_kernel=False)
    return AsyncKernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=specs)


def check_png(path: Path) -> str:
    """Raise Failure unless ``path`` is a real PNG with something drawn on it; describe it."""
    if not path.is_file():
        raise Failure(f"{path.name}: not written")
    data = path.read_bytes()
    if len(data) < 1024:
        raise Failure(f"{path.name}: only {len(data)} bytes")
    if data[:8] != PNG_SIGNATURE or data[12:16] != b"IHDR":
        raise Failure(f"{path.name}: not a PNG (starts {data[:16]!r})")
    width, height = struct.unpack(">II", data[16:24])
    if width < 100 or height < 100:
        raise Failure(f"{path.name}: {width} x {height} pixels, too small for a figure")

    import matplotlib.image
    import numpy as np

    pixels = np.asarray(matplotlib.image.imread(path))
    if pixels.shape[:2] != (height, width):
        raise Failure(f"{path.name}: decodes to shape {pixels.shape}, the header says {width} x {height}")
    channels = pixels if pixels.ndim == 3 else pixels[..., None]
    rgb = channels[..., :3].reshape(-1, min(3, channels.shape[-1])).astype(float)
    background = np.median(rgb, axis=0)
    inked = float(np.mean(np.abs(rgb - background).max(axis=1) > 0.1))
    colours = len(np.unique((rgb * 255).astype(np.uint8), axis=0))
    if inked < 0.01 or colours < 16:
        raise Failure(
            f"{path.name}: looks blank ({inked:.1%} of the pixels differ from the background, {colours} colours)"
        )
    return f"{width} x {height} px, {len(data) / 1024:.0f} KiB, {inked:.0%} inked, {colours} colours"


def run_notebook(path: Path, out_dir: Path, cell_timeout: int, kernel_dir: Path) -> None:
    """Execute one notebook into ``out_dir``; raise Failure on a cell error or a missing or broken figure."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

    book = nbformat.read(path, as_version=4)
    figures = book.metadata.get("telar", {}).get("figures")
    if not figures:
        raise Failure(f"{path.name}: its metadata names no figures (telar.figures); list the PNG files it writes")
    for name in figures:
        (out_dir / name).unlink(missing_ok=True)  # a figure left by an earlier run proves nothing
    client = NotebookClient(
        book,
        km=kernel_manager(kernel_dir / path.stem),
        timeout=cell_timeout,
        allow_errors=False,
        record_timing=True,
        resources={"metadata": {"path": str(out_dir)}},
    )
    try:
        client.execute()
    except CellExecutionError as e:
        raise Failure(f"{path.name}: a cell failed:\n{ANSI_ESCAPE.sub('', str(e))}") from None
    except CellTimeoutError as e:
        raise Failure(f"{path.name}: a cell ran longer than {cell_timeout} s:\n{ANSI_ESCAPE.sub('', str(e))}") from None
    except DeadKernelError as e:
        raise Failure(f"{path.name}: the kernel died: {e}") from None
    finally:
        nbformat.write(book, out_dir / path.name)
    for name in figures:
        print(f"    {name}: {check_png(out_dir / name)}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out_dir", type=Path, help="where the executed notebooks and their figures go")
    parser.add_argument("--cell-timeout", type=int, default=300, help="seconds one cell may run (default 300)")
    parser.add_argument(
        "--notebooks", type=Path, default=NOTEBOOKS, help="folder of the notebooks (default examples/notebooks)"
    )
    args = parser.parse_args()

    binary = Path(os.environ.get("TELAR_BIN", str(DEFAULT_BIN)))
    if not binary.is_file():
        print(f"run_notebooks: no telar binary at {binary}: build it (cargo build) or set TELAR_BIN", file=sys.stderr)
        return 2
    notebooks = sorted(args.notebooks.glob("*.ipynb"))
    if not notebooks:
        print(f"run_notebooks: no notebooks in {args.notebooks}", file=sys.stderr)
        return 1
    out_dir = args.out_dir.resolve()
    out_dir.mkdir(parents=True, exist_ok=True)

    failures: list[str] = []
    with tempfile.TemporaryDirectory(prefix="telar-notebooks-") as tmp:
        base = Path(tmp)
        try:
            proc, url, log = start_server(binary, base)
        except RuntimeError as e:
            print(f"run_notebooks: {e}", file=sys.stderr)
            return 2
        print(f"telar serve at {url} ({binary}), data in {base / 'data'}", flush=True)
        os.environ["TELAR_URL"] = url
        os.environ["TELAR_NOTEBOOK_OUT"] = str(out_dir)
        os.environ.pop("TELAR_TOKEN", None)  # this server runs without auth
        total = time.monotonic()
        try:
            for path in notebooks:
                print(f"{path.relative_to(REPO_ROOT) if path.is_relative_to(REPO_ROOT) else path}: running", flush=True)
                started = time.monotonic()
                try:
                    run_notebook(path, out_dir, args.cell_timeout, base / "kernels")
                except Failure as e:
                    failures.append(path.name)
                    print(f"  FAILED after {time.monotonic() - started:.1f} s: {e}", file=sys.stderr, flush=True)
                else:
                    print(f"  ok in {time.monotonic() - started:.1f} s", flush=True)
        finally:
            stop_server(proc)
            shutil.copyfile(log, out_dir / "server.log")
        if proc.returncode not in (0, -signal.SIGTERM):
            print(
                f"run_notebooks: telar serve ended with {proc.returncode}; see {out_dir / 'server.log'}",
                file=sys.stderr,
            )
            failures.append("telar serve")

    failed = [name for name in failures if name.endswith(".ipynb")]
    print(f"{len(notebooks)} notebooks in {time.monotonic() - total:.1f} s; output in {out_dir}")
    print(f"notebooks: {len(notebooks) - len(failed)} passed, {len(failed)} failed")
    if failures:
        print(f"run_notebooks: FAILED: {', '.join(failures)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
