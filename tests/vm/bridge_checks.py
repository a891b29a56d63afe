"""Runs INSIDE the VM (tools/vm): the bridge over a real kernel vcan0, in one boot.

Usage: python tests/vm/bridge_checks.py SHARE [CHECK ...]

SHARE is a directory shared read-write with the host. The host puts its inputs in
SHARE/inputs/ (see tests/vm/test_vm_bridge.py; among them a snapshot of bench.yaml that
every run here uses, so the host's offline reference uses the very same file); each check
runs its processes with run directories under a private dir in /tmp (the guest's tmpfs:
writing the recording over 9p during a realtime run would cost ticks), then copies what
the host asserts on to SHARE/<check>/. SHARE/results.json holds
{check: {"ok", "detail", "elapsed_s"}}, rewritten after every check, so a later hang still
leaves the earlier results.

This script only runs things and collects their output: it imports nothing but the
standard library (importing numpy costs ~8 s under TCG) and judges almost nothing; the
host-side tests compare the files with numpy and cantools. Nothing here asserts wall-clock
timing. Checks:

  lockstep     hil dsp + hil run (two processes, socketcan/vcan0, lock-step, step, 2 s),
               candump -L vcan0 capturing the whole exchange        (issue 5, items 1, 2)
  inject       the same, paused mid-run (SIGSTOP on hil dsp, so the plant waits for the
               answer of one tick) while cansend puts one frame of each bad kind on the
               bus; SIGCONT, the run goes on                         (item 3)
  replay       canplayer plays a hil loop recording's DSP frames into hil run (realtime,
               50 Hz)                                                (item 4)
  dsp_killed   hil dsp SIGKILLed during a realtime hil run (50 Hz)    (item 5)
  realtime     hil dsp + hil run in realtime at 200 Hz and at 50 Hz, figures only (item 6)
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

CAN = "vcan0"
MARK_FRAME = "7FE#CAFE"  # candump is listening once this shows up in its output
STEP_S = "2"  # lock-step duration (the host's offline reference uses the same)
REPLAY_RECORD_S = "5"  # the host records this long; the replayed run is shorter, so the
REPLAY_RUN_S = "4"  # replay outlasts it (no watchdog trip at its end)
START_TIMEOUT_S = 240.0  # python + numpy + can start in ~15 s under TCG; 2 at once, loaded host
# Realtime under TCG on 1 vCPU: one tick costs ~6 ms of CPU for the plant alone and ~10 ms
# for plant + DSP (p99 ~30 ms, hiccups to ~150 ms), so 200 Hz cannot keep its deadlines
# (it runs behind, ticks back to back). Where the check needs the deadlines kept (replay,
# the watchdog after a kill) it runs at 50 Hz with a 200 ms watchdog; check 6 reports both.
LOW_RATE = ["--rate-hz", "50", "--watchdog-ms", "200"]
FAST_RATE = ["--rate-hz", "200", "--watchdog-ms", "20"]
SPIN = ["--spin-ms", "0"]  # hil run only; 1 vCPU: a busy-wait would starve the DSP


def hil(*args: str) -> list[str]:
    return [sys.executable, "-m", "hil", *args]


def plant_run(work: Path, *args: str) -> Proc:
    """`hil run` on vcan0 into work/run, waiting for its DSP as long as a start may take."""
    return Proc("run", hil("run", "--bus", CAN, *args, "--out", str(work / "run"), "--quiet",
                           "--wait-dsp-s", str(START_TIMEOUT_S)), work)


class Proc:
    """A child process with stdout/stderr in files of ``work``."""

    def __init__(self, name: str, argv: list[str], work: Path):
        self.name, self.argv = name, argv
        self.out_path, self.err_path = work / f"{name}.stdout", work / f"{name}.stderr"
        self._out = open(self.out_path, "w")  # noqa: SIM115
        self._err = open(self.err_path, "w")  # noqa: SIM115
        self.t0 = time.monotonic()
        self.p = subprocess.Popen(
            argv, stdin=subprocess.DEVNULL, stdout=self._out, stderr=self._err
        )

    def wait(self, timeout_s: float) -> int:
        try:
            return self.p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.p.kill()
            self.p.wait()
            raise RuntimeError(
                f"{self.name} did not finish within {timeout_s:g} s: killed\n" + self.tail()
            ) from None
        finally:
            self._out.flush()
            self._err.flush()

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()

    def tail(self, n: int = 3000) -> str:
        out = []
        for path in (self.out_path, self.err_path):
            try:
                text = path.read_text(errors="replace")
            except OSError:
                text = ""
            out.append(f"--- {self.name} {path.suffix[1:]}:\n{text[-n:]}")
        return "\n".join(out)

    def info(self) -> dict:
        return {
            "argv": self.argv,
            "returncode": self.p.returncode,
            "elapsed_s": round(time.monotonic() - self.t0, 2),
        }


class Candump:
    """``candump -L vcan0`` into a file, line-buffered so the file can be watched."""

    def __init__(self, path: Path, work: Path):
        self.path = path
        self._f = open(path, "w")  # noqa: SIM115
        self.p = subprocess.Popen(
            ["stdbuf", "-oL", "candump", "-L", CAN],
            stdout=self._f,
            stderr=open(work / "candump.stderr", "w"),
        )  # noqa: SIM115
        deadline = time.monotonic() + 60
        while MARK_FRAME not in path.read_text():
            if time.monotonic() > deadline or self.p.poll() is not None:
                raise RuntimeError(f"candump not listening after 60 s (rc {self.p.poll()})")
            subprocess.run(["cansend", CAN, MARK_FRAME], check=True)
            time.sleep(0.2)

    def size(self) -> int:
        return self.path.stat().st_size

    def lines(self) -> list[str]:
        return self.path.read_text().splitlines()

    def stop(self) -> int:
        time.sleep(0.3)  # frames still on their way to the socket
        self.p.send_signal(signal.SIGINT)
        try:
            rc = self.p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.p.kill()
            rc = self.p.wait()
        self._f.close()
        return rc


def wait_for(pred, timeout_s: float, what: str, procs=(), every_s: float = 0.2) -> float:
    """Poll ``pred`` until true; fail early if one of ``procs`` has exited."""
    t0 = time.monotonic()
    while not pred():
        for p in procs:
            if p.p.poll() is not None:
                raise RuntimeError(
                    f"{p.name} exited ({p.p.returncode}) while waiting for {what}\n{p.tail()}"
                )
        if time.monotonic() - t0 > timeout_s:
            raise RuntimeError(
                f"timed out after {timeout_s:g} s waiting for {what}\n"
                + "\n".join(p.tail() for p in procs)
            )
        time.sleep(every_s)
    return time.monotonic() - t0


def count_id(cd: Candump, can_id: str) -> int:
    return sum(1 for ln in cd.lines() if f" {can_id}#" in ln)


def collect(
    run_dir: Path, dest: Path, names=("signals.csv", "summary.json", "events.jsonl", "traffic.log")
) -> None:
    dest.mkdir(parents=True, exist_ok=True)
    for name in names:
        if (run_dir / name).is_file():
            shutil.copy2(run_dir / name, dest / name)


def copy_logs(work: Path, dest: Path) -> None:
    dest.mkdir(parents=True, exist_ok=True)
    for p in work.glob("*.std*"):
        shutil.copy2(p, dest / p.name)


def scenario_args(preset: str, duration_s: str) -> list[str]:
    return ["--preset", preset, "--scenario", "step", "--duration-s", duration_s]


def two_process_run(
    work: Path,
    dest: Path,
    preset: str,
    duration_s: str,
    plant_extra: list,
    dsp_extra: list,
    during=None,
) -> dict:
    """hil dsp, then hil run on vcan0, with candump running; ``during(dsp, run, cd)``."""
    cd = Candump(work / "candump.log", work)
    sc = scenario_args(preset, duration_s)
    dsp = Proc(
        "dsp",
        hil(
            "dsp",
            "--bus",
            CAN,
            *sc,
            "--controller",
            "smc_rbf",
            "--idle-timeout-s",
            "120",
            *dsp_extra,
        ),
        work,
    )
    run = plant_run(work, *sc, *plant_extra)
    info: dict = {}
    try:
        if during is not None:
            info.update(during(dsp, run, cd) or {})
        # a DSP that fails to start (bad option, import error) must not leave the plant
        # waiting for it until --wait-dsp-s
        deadline = time.monotonic() + START_TIMEOUT_S + 300
        while run.p.poll() is None and time.monotonic() < deadline:
            if dsp.p.poll() not in (None, 0, -signal.SIGKILL):
                raise RuntimeError(f"hil dsp exited with {dsp.p.returncode}\n{dsp.tail()}")
            time.sleep(0.2)
        run_rc = run.wait(1)
        try:
            dsp_rc = dsp.wait(60)
        except RuntimeError as e:
            dsp_rc = None
            info["dsp_wait"] = str(e)
    finally:
        run.kill()
        dsp.kill()
        info["candump_rc"] = cd.stop()
        collect(work / "run", dest)
        shutil.copy2(work / "candump.log", dest / "candump.log")
        copy_logs(work, dest)
    info.update(
        run=run.info(),
        dsp=dsp.info(),
        run_rc=run_rc,
        dsp_rc=dsp_rc,
        dsp_said=dsp.err_path.read_text().strip().splitlines()[-1:],
    )
    return info


# -- the checks ----------------------------------------------------------------------------
def check_lockstep(work: Path, dest: Path, inputs: Path) -> dict:
    return two_process_run(
        work, dest, str(inputs / "bench.yaml"), STEP_S, ["--mode", "lockstep"], []
    )


def check_inject(work: Path, dest: Path, inputs: Path) -> dict:
    frames = json.loads((inputs / "frames.json").read_text())
    preset = str(inputs / "bench-lockstep-timeout.yaml")  # a pause longer than 2 s is no fault

    def during(dsp: Proc, run: Proc, cd: Candump) -> dict:
        # the run is well under way: a few hundred commands answered
        waited = wait_for(
            lambda: cd.size() > 40_000, START_TIMEOUT_S, "the run to start", (dsp, run)
        )
        os.kill(dsp.p.pid, signal.SIGSTOP)
        try:
            # the plant now waits for the answer to its last tick: the bus goes quiet
            last, quiet_since = cd.size(), time.monotonic()
            while time.monotonic() - quiet_since < 0.6:
                time.sleep(0.1)
                if cd.size() != last:
                    last, quiet_since = cd.size(), time.monotonic()
            cmds = [ln.split()[2] for ln in cd.lines() if " 100#" in ln]
            if not cmds:
                raise RuntimeError("no DSP_TorqueCmd captured before the pause")
            stale = cmds[-1]  # the command the plant accepted last: its counter, again
            data = bytes.fromhex(stale.split("#")[1])
            bad_crc = bytes([data[0] ^ 0xFF]) + data[1:]
            sent = {
                "bad_crc": "100#" + bad_crc.hex().upper(),
                "wrong_dlc": "100#" + data[:5].hex().upper(),
                "unknown_id": "7FF#" + data.hex().upper(),
                "out_of_range": frames["out_of_range"],
                "counter_repeat": stale,
            }
            rcs = {}
            for reason, frame in sent.items():
                rcs[reason] = subprocess.run(["cansend", CAN, frame]).returncode
            time.sleep(0.5)
            if run.p.poll() is not None:
                raise RuntimeError(f"hil run exited during the injection\n{run.tail()}")
        finally:
            os.kill(dsp.p.pid, signal.SIGCONT)
        return {
            "waited_for_run_s": round(waited, 1),
            "injected": sent,
            "cansend_rc": rcs,
            "commands_before_pause": len(cmds),
        }

    return two_process_run(work, dest, preset, STEP_S, ["--mode", "lockstep"], [], during)


def check_replay(work: Path, dest: Path, inputs: Path) -> dict:
    log = inputs / "dsp_commands.log"
    channel = log.read_text().split(None, 2)[1]
    cd = Candump(work / "candump.log", work)
    run = plant_run(work, "--mode", "realtime", *LOW_RATE, *SPIN,
                    *scenario_args(str(inputs / "bench.yaml"), REPLAY_RUN_S))
    player = None
    info: dict = {"log_channel": channel}
    try:
        # the plant sends idle heartbeats while it waits for the DSP: then it listens
        info["waited_for_plant_s"] = round(
            wait_for(lambda: count_id(cd, "300") > 0, START_TIMEOUT_S, "the plant", (run,)), 1
        )
        player = Proc("canplayer", ["canplayer", "-I", str(log), f"{CAN}={channel}"], work)
        player_rc = player.wait(120)
        run_rc = run.wait(120)
    finally:
        run.kill()
        if player is not None:
            player.kill()
        info["candump_rc"] = cd.stop()
        collect(work / "run", dest)
        shutil.copy2(work / "candump.log", dest / "candump.log")
        copy_logs(work, dest)
    info.update(run=run.info(), canplayer=player.info(), run_rc=run_rc, player_rc=player_rc)
    return info


def check_dsp_killed(work: Path, dest: Path, inputs: Path) -> dict:
    def during(dsp: Proc, run: Proc, cd: Candump) -> dict:
        waited = wait_for(
            lambda: count_id(cd, "100") >= 50,
            START_TIMEOUT_S,
            "50 commands",
            (dsp, run),
            every_s=0.1,
        )
        os.kill(dsp.p.pid, signal.SIGKILL)
        killed_at = time.time()
        n = count_id(cd, "100")
        return {
            "waited_for_run_s": round(waited, 1),
            "killed_at_wall_s": killed_at,
            "commands_before_kill": n,
        }

    return two_process_run(
        work,
        dest,
        str(inputs / "bench.yaml"),
        "4",
        ["--mode", "realtime", *LOW_RATE, *SPIN],
        LOW_RATE,
        during,
    )


def check_realtime(work: Path, dest: Path, inputs: Path) -> dict:
    """Two runs, 3 s each: 200 Hz (watchdog 20 ms) and 50 Hz (watchdog 200 ms)."""
    info = {}
    for label, rate in (("200hz", FAST_RATE), ("50hz", LOW_RATE)):
        sub = work / label
        sub.mkdir()
        info[label] = two_process_run(
            sub,
            dest / label,
            str(inputs / "bench.yaml"),
            "3",
            ["--mode", "realtime", *rate, *SPIN],
            rate,
        )
        info[label]["rate_args"] = rate
    return info


CHECKS = {
    "lockstep": check_lockstep,
    "inject": check_inject,
    "replay": check_replay,
    "dsp_killed": check_dsp_killed,
    "realtime": check_realtime,
}


def main() -> int:
    share = Path(sys.argv[1])
    names = sys.argv[2:] or list(CHECKS)
    inputs = share / "inputs"
    results: dict = {
        "_guest": {
            "uname": os.uname().release,
            "in_vm": os.environ.get("STABILIZER_IN_VM"),
            "python": sys.version.split()[0],
        }
    }
    root = Path(tempfile.mkdtemp(prefix="bridge-checks-"))
    for name in names:
        work = root / name
        work.mkdir()
        t0 = time.monotonic()
        print(f"bridge-checks: {name} ...", flush=True)
        try:
            detail = CHECKS[name](work, share / name, inputs)
            results[name] = {"ok": True, "detail": detail}
        except Exception:
            results[name] = {"ok": False, "detail": traceback.format_exc()}
        results[name]["elapsed_s"] = round(time.monotonic() - t0, 1)
        print(
            f"bridge-checks: {name} {'ok' if results[name]['ok'] else 'FAILED'} "
            f"in {results[name]['elapsed_s']} s",
            flush=True,
        )
        tmp = share / "results.json.tmp"
        tmp.write_text(json.dumps(results, indent=2, default=str))
        os.replace(tmp, share / "results.json")
    shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
