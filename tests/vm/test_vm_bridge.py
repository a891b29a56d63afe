"""The bridge over a real kernel vcan0 (issue 5, "What runs inside the VM", items 1-6).

One VM boot runs tests/vm/bridge_checks.py, which runs every scenario inside the guest
(hil dsp / hil run as separate processes on socketcan/vcan0, candump, cansend, canplayer)
and copies the run directories back through a shared tmp dir. The tests below judge those
files on the host (numpy, cantools): one test per check, all reading the same module-scoped
result. Before the boot the host prepares the inputs (a hil loop recording to replay, a
torque frame out of range with a valid CRC, a preset with a long lock-step timeout) and
starts the offline references (`hil sim --quantize-wire`) in the background.

Inside the VM (TCG, 1 vCPU) nothing about wall-clock time is asserted; the realtime
figures are printed and attached to the report (record_property), not judged.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pytest
import yaml

import protocol
from hil.record.signals_file import read_signals

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(HERE))
import bridge_checks  # noqa: E402

pytestmark = pytest.mark.vm

VM_TIMEOUT_S = 900
LSB = protocol.ANGLE_RESOLUTION_RAD


# -- host-side inputs -----------------------------------------------------------------------
def hil(*args: str) -> list[str]:
    return [sys.executable, "-m", "hil", *args]


def out_of_range_frame() -> str:
    """DSP_TorqueCmd with tau_az raw 32600 (65.2 kN*m > 65 kN*m), CRC valid: cansend text."""
    from protocol.catalogue import layouts
    from protocol.e2e import profile2_crc

    payload = bytearray(8)
    payload[1] = (int(protocol.Mode.ENABLE) << 4) | 5
    payload[2:4] = (32600).to_bytes(2, "little", signed=True)
    payload[0] = profile2_crc(payload, layouts()["DSP_TorqueCmd"].data_ids)
    msg = can.Message(arbitration_id=0x100, data=payload, is_extended_id=False)
    with pytest.raises(protocol.RangeError):  # it is what it claims to be
        protocol.decode(msg)
    return "100#" + bytes(payload).hex().upper()


def snapshot_presets(dest: Path) -> tuple[Path, Path]:
    """A copy of bench.yaml, and one with bridge.lockstep_timeout_ms = 60 s (the injection
    pauses the DSP for longer than the 2 s default). Guest and host reference both use these
    copies, so an edit of configs/presets/bench.yaml during the session cannot split them."""
    src = (REPO / "configs" / "presets" / "bench.yaml").read_text()
    snapshot = dest / "bench.yaml"
    snapshot.write_text(src)
    data = yaml.safe_load(src)
    data["bridge"]["lockstep_timeout_ms"] = 60_000
    data["description"] = "bench with a 60 s lock-step timeout (tests/vm/test_vm_bridge.py)"
    path = dest / "bench-lockstep-timeout.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return snapshot, path


REPLAY_CHANNEL = "dsp0"


def dsp_commands_log(rec_dir: Path, dest: Path) -> Path:
    """The DSP's frames (IDs 100, 310) of a hil loop recording, for canplayer.

    hil loop on the virtual bus logs the frames it received under the bus's private
    channel name (``stabilizer-hil-<pid>-<ns>``, 30+ characters); canplayer refuses a log
    interface name longer than IFNAMSIZ ("log-if interface name ... too long!"), so the
    channel is renamed to a short one here and mapped with ``-I file vcan0=dsp0``.
    """
    lines = []
    for line in (rec_dir / "traffic.log").read_text().splitlines():
        ts, _channel, frame, *rest = line.split()
        if frame.split("#")[0] in ("100", "310"):
            lines.append(" ".join([ts, REPLAY_CHANNEL, frame, *rest]))
    path = dest / "dsp_commands.log"
    path.write_text("\n".join(lines) + "\n")
    return path


def decode_log(path: Path) -> list[tuple[str, dict, float]]:
    """(message name, values, timestamp) of every known frame, decoded by cantools."""
    db = protocol.database()
    out = []
    with can.LogReader(str(path)) as reader:
        for msg in reader:
            try:
                m = db.get_message_by_frame_id(msg.arbitration_id)
            except KeyError:
                continue
            if len(msg.data) != m.length:
                continue
            out.append(
                (
                    m.name,
                    db.decode_message(msg.arbitration_id, msg.data, decode_choices=False),
                    msg.timestamp,
                )
            )
    return out


class Guest:
    def __init__(self, share: Path):
        self.share = share
        self.run = None
        self.error: str | None = None
        self.results: dict | None = None
        self.refs: dict[str, Path] = {}
        self.ref_procs: dict[str, subprocess.Popen] = {}
        self.recording: Path | None = None

    def ref(self, name: str) -> dict:
        p = self.ref_procs[name]
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, f"hil sim for {name} failed:\n{err[-3000:]}"
        return read_signals(self.refs[name] / "signals.csv")

    def output(self) -> str:
        if self.run is None:
            return self.error or "no run"
        return (
            f"exit {self.run.returncode}, boot {self.run.boot_s} s, total "
            f"{self.run.total_s:.0f} s\nstdout:\n{self.run.stdout[-3000:]}\nstderr:\n"
            f"{self.run.stderr[-3000:]}\nconsole tail:\n{self.run.console[-1500:]}"
        )

    def check(self, name: str) -> dict:
        assert self.results is not None and name in self.results, (
            f"the guest wrote no result for {name!r}\n{self.output()}"
        )
        r = self.results[name]
        assert r["ok"], f"{name} failed in the guest:\n{r['detail']}"
        return r["detail"]

    def dir(self, name: str) -> Path:
        return self.share / name


@pytest.fixture(scope="module")
def guest(vm_run, tmp_path_factory):
    share = tmp_path_factory.mktemp("vm-bridge")
    inputs = share / "inputs"
    inputs.mkdir()
    g = Guest(share)
    # the recording to replay: hil loop on the host (virtual bus), realtime, the rate the
    # guest's hil run will use
    rec = share / "host_recording"
    p = subprocess.run(
        hil(
            "loop",
            "--mode",
            "realtime",
            *bridge_checks.LOW_RATE,
            "--duration-s",
            bridge_checks.REPLAY_RECORD_S,
            "--out",
            str(rec),
            "--quiet",
        ),
        capture_output=True,
        text=True,
        timeout=300,
        cwd=REPO,
    )
    assert p.returncode == 0, f"hil loop (the recording to replay) failed:\n{p.stderr[-3000:]}"
    g.recording = rec
    dsp_commands_log(rec, inputs)
    (inputs / "frames.json").write_text(json.dumps({"out_of_range": out_of_range_frame()}))
    bench, long_timeout = snapshot_presets(inputs)
    # offline references, in the background while the VM runs
    for name, preset_arg in (("lockstep", str(bench)), ("inject", str(long_timeout))):
        out = share / f"sim-{name}"
        g.refs[name] = out
        g.ref_procs[name] = subprocess.Popen(
            hil(
                "sim",
                "--quantize-wire",
                "--preset",
                preset_arg,
                "--scenario",
                "step",
                "--controller",
                "smc_rbf",
                "--duration-s",
                bridge_checks.STEP_S,
                "--out",
                str(out),
            ),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            cwd=REPO,
        )
    try:
        g.run = vm_run(
            [sys.executable, str(HERE / "bridge_checks.py"), str(share)],
            cwd=REPO,
            timeout_s=VM_TIMEOUT_S,
            shares=[share],
        )
    except Exception as e:  # noqa: BLE001 - VMTimeout/VMError: partial results still count
        g.error = f"{type(e).__name__}: {e}\nstdout:\n{getattr(e, 'stdout', '')[-3000:]}"
    res = share / "results.json"
    g.results = json.loads(res.read_text()) if res.is_file() else None
    print(f"\nVM bridge checks: {g.output().splitlines()[0]}")
    yield g
    for proc in g.ref_procs.values():
        if proc.poll() is None:
            proc.kill()


def summary(d: Path) -> dict:
    return json.loads((d / "summary.json").read_text())


def events(d: Path) -> list[dict]:
    return [json.loads(ln) for ln in (d / "events.jsonl").read_text().splitlines()]


def assert_recording_complete(d: Path, s: dict) -> dict:
    sig = read_signals(d / "signals.csv")
    assert len(sig["tick"]) == s["loop"]["ticks"] == s["loop"]["rows_logged"]
    np.testing.assert_array_equal(sig["tick"], np.arange(len(sig["tick"])))
    n_traffic = len((d / "traffic.log").read_text().splitlines())
    assert n_traffic == s["loop"]["frames_logged"], (n_traffic, s["loop"]["frames_logged"])
    assert len(events(d)) == s["loop"]["events_logged"]
    return sig


def assert_equals_offline(sig: dict, ref: dict) -> float:
    assert len(sig["tick"]) == len(ref["tick"]), (len(sig["tick"]), len(ref["tick"]))
    worst = 0.0
    for col in ("theta_az_rad", "theta_el_rad", "q_az_rad", "q_el_rad"):
        np.testing.assert_allclose(sig[col], ref[col], rtol=0, atol=1e-9, err_msg=col)
        worst = max(worst, float(np.max(np.abs(sig[col] - ref[col]))))
    for col in ("tau_cmd_az_nm", "tau_cmd_el_nm"):
        np.testing.assert_allclose(sig[col], ref[col], rtol=0, atol=1e-6, err_msg=col)
    return worst


# -- 1. two processes, lock-step, over the kernel's vcan0 == hil sim --quantize-wire --------
def test_lockstep_two_processes_on_vcan0_equal_offline_sim(guest):
    detail = guest.check("lockstep")
    d = guest.dir("lockstep")
    assert detail["run_rc"] == 0 and detail["dsp_rc"] == 0, detail
    s = summary(d)
    assert s["mode"] == "lockstep" and s["ended"] == "completed", s["ended"]
    assert s["loop"]["rejected"] == {} and s["loop"]["safe_state_entries"] == 0
    assert "socketcan" in s["bus"] and "vcan0" in s["bus"], s["bus"]
    sig = assert_recording_complete(d, s)
    assert len(sig["tick"]) == 1000 * float(bridge_checks.STEP_S)
    worst = assert_equals_offline(sig, guest.ref("lockstep"))
    print(
        f"lock-step on vcan0 vs hil sim --quantize-wire: max |d theta, q| = {worst:.3g} rad, "
        f"{s['loop']['ticks']} ticks in {s['loop']['wall_time_s']:.1f} s (TCG)"
    )


# -- 2. candump's capture decodes (cantools, the project's DBC) to signals.csv -----------------
def test_candump_capture_decodes_to_the_signals(guest):
    guest.check("lockstep")
    d = guest.dir("lockstep")
    sig = read_signals(d / "signals.csv")
    n = len(sig["tick"])
    frames = decode_log(d / "candump.log")
    angles = [v for name, v, _ in frames if name == "PLANT_Angles"]
    rates = [v for name, v, _ in frames if name == "PLANT_Rates"]
    torques: dict[int, dict] = {}
    for name, v, _ in frames:
        if name == "DSP_TorqueCmd":
            assert v["tick_echo"] not in torques, f"two commands answer tick {v['tick_echo']}"
            torques[v["tick_echo"]] = v
    # one PLANT_Angles/PLANT_Rates per tick in tick order, plus the last one after the last
    # step; one command per tick (the DSP also answers that last one: the plant has gone)
    assert len(angles) == len(rates) == n + 1, (len(angles), len(rates), n)
    assert sorted(torques) in (list(range(n)), list(range(n + 1))), sorted(torques)[-3:]
    for i, (a, r) in enumerate(zip(angles, rates, strict=True)):
        assert (a["tick_hi"] << 4) | a["counter"] == i % 256
        assert r["tick"] == i % 4096
    for axis in ("az", "el"):
        q = np.array([v[f"q_{axis}_rad"] for v in angles[:n]])
        np.testing.assert_allclose(q, sig[f"q_enc_{axis}_rad"], rtol=0, atol=LSB / 2 + 1e-12)
        tau = np.array([torques[t][f"tau_{axis}_nm"] for t in range(n)])
        np.testing.assert_array_equal(tau, sig[f"tau_cmd_{axis}_nm"])
    # and candump saw exactly what the plant logged it sent (its own traffic.log, T lines
    # are not marked: compare the plant's frames, IDs 200/201/300, by payload)
    plant_log = [
        ln.split()[2]
        for ln in (d / "traffic.log").read_text().splitlines()
        if ln.split()[2][:3] in ("200", "201", "300")
    ]
    captured = [
        ln.split()[2]
        for ln in (d / "candump.log").read_text().splitlines()
        if ln.split()[2][:3] in ("200", "201", "300")
    ]
    assert captured == plant_log


# -- 3. cansend: malformed frames mid-run, rejected by reason, run unaffected ---------------
def test_cansend_malformed_frames_are_rejected_by_reason_and_change_nothing(guest):
    detail = guest.check("inject")
    d = guest.dir("inject")
    assert all(rc == 0 for rc in detail["cansend_rc"].values()), detail["cansend_rc"]
    assert detail["run_rc"] == 0 and detail["dsp_rc"] == 0, detail
    s = summary(d)
    assert s["ended"] == "completed" and s["exit_code"] == 0 and s["error"] is None
    # the DSP was paused while the plant waited for one tick's answer: exactly one of each
    assert s["loop"]["rejected"] == {reason: 1 for reason in detail["injected"]}, (
        s["loop"]["rejected"],
        detail["injected"],
    )
    assert s["loop"]["safe_state_entries"] == 0 and s["loop"]["first_fault"] is None
    rejected = [e for e in events(d) if e["kind"] == "rejected"]
    assert sorted(e["detail"].split()[0] for e in rejected) == sorted(detail["injected"])
    assert len({e["tick"] for e in rejected}) == 1  # all at the tick the plant waited on
    sig = assert_recording_complete(d, s)
    assert 0 < rejected[0]["tick"] < len(sig["tick"]) - 1  # mid-run, not at an end
    worst = assert_equals_offline(sig, guest.ref("inject"))
    print(
        f"injected at tick {rejected[0]['tick']}: {s['loop']['rejected']}; "
        f"still equal to hil sim (max |d| {worst:.3g} rad); DSP: {detail['dsp_said']}"
    )


# -- 4. canplayer: a recorded session's DSP frames drive hil run ----------------------------
def test_canplayer_replay_drives_the_plant(guest, record_property):
    detail = guest.check("replay")
    d = guest.dir("replay")
    assert detail["player_rc"] == 0, detail
    s = summary(d)
    sig = assert_recording_complete(d, s)
    replayed = {
        v["tick_echo"]: v
        for name, v, _ in decode_log(guest.share / "inputs" / "dsp_commands.log")
        if name == "DSP_TorqueCmd"
    }
    tick = sig["tick"].astype(int)
    age_f = sig["cmd_age_ticks"]  # NaN: no command yet
    age = np.where(np.isfinite(age_f), age_f, 0).astype(int)
    safe = [e for e in events(d) if e["kind"] == "safe_state"]
    # no watchdog trip while the replay ran. The run is shorter than the recording, but a
    # plant starved in the 1-vCPU guest (seen once: 1.8 s of run delay in a 5 s run) falls
    # so far behind that the replay ends first; a trip after the last replayed command
    # arrived is then the watchdog doing its job, not a fault of the replay.
    echo_all = tick - age
    changes = np.flatnonzero(np.isfinite(age_f[1:]) & (np.diff(echo_all) != 0)) + 1
    last_new_cmd_tick = int(tick[changes[-1]]) if len(changes) else -1
    during = [e for e in safe if e["tick"] <= last_new_cmd_tick]
    assert not during, (
        f"the plant went safe while replayed commands still came (last new command at tick "
        f"{last_new_cmd_tick}): {during}; loop {s['loop']}"
    )
    # cmd_age_ticks is tick - tick_echo (negative when replayed traffic leads the plant),
    # NaN before the first command: from the first command on, one is always held
    held_any = np.isfinite(age_f)
    first = int(np.argmax(held_any))
    assert held_any[first], "no replayed command reached the plant"
    assert np.all(held_any[first:]), "a tick after the first command held none"
    for k in range(first):
        assert (sig["tau_cmd_az_nm"][k], sig["tau_cmd_el_nm"][k]) == (0.0, 0.0), k
    # the ticks before a trip at the replay's end (safe state zeroes the command column)
    end = min((e["tick"] for e in safe), default=len(age))
    used = (np.arange(len(age)) >= first) & (tick < end)
    assert used.sum() > 0.9 * end, f"only {used.sum()} of {end} ticks had a command"
    echo = tick[used] - age[used]
    assert set(echo.tolist()) <= set(replayed), "a tick held a command that was not replayed"
    # in order: the plant always holds the newest command
    assert np.all(np.diff(echo) >= 0)
    # every tick applied exactly the replayed command it was holding (mode ENABLE, not safe)
    for col, key in (("tau_cmd_az_nm", "tau_az_nm"), ("tau_cmd_el_nm", "tau_el_nm")):
        want = np.array([replayed[e][key] for e in echo])
        np.testing.assert_array_equal(sig[col][used], want, err_msg=col)
    distinct = len(set(echo.tolist()))
    figures = {
        "ticks": s["loop"]["ticks"],
        "replayed_commands_used": distinct,
        "replayed_commands_in_log": len(replayed),
        "first_tick_holding_a_command": first,
        "cmd_age_ticks": {
            "min": int(age[used].min()),
            "median": float(np.median(age[used])),
            "max": int(age[used].max()),
        },
        "tick_late_ms_p99": s["loop"]["tick_late_us"]["p99"] / 1e3,
        "commands_ahead": s["loop"]["commands_ahead"],
        "commands_on_time": s["loop"]["commands_on_time"],
        "overruns": s["loop"]["overruns"],
        "first_fault": s["loop"]["first_fault"],
        "safe_state_entries": s["loop"]["safe_state_entries"],
    }
    record_property("replay_figures", json.dumps(figures))
    print(f"canplayer replay: {json.dumps(figures)}")
    # a trip after the replay ran out is a fault all the same: exit code 1
    assert s["ended"] == ("fault" if safe else "completed"), figures
    assert s["exit_code"] == (1 if safe else 0), figures
    # how many ticks get a fresh command depends on how the 1-vCPU guest schedules the
    # plant against canplayer (138 of 200 seen in a CI run, most in others): a figure in
    # replay_figures, not an assertion (nothing about timing is asserted in the VM)
    assert distinct > 0, figures


# -- 5. the DSP process SIGKILLed mid-run ------------------------------------------------------
def test_dsp_killed_mid_run_plant_goes_safe_within_the_watchdog(guest, record_property):
    detail = guest.check("dsp_killed")
    d = guest.dir("dsp_killed")
    assert detail["dsp_rc"] == -9, detail  # SIGKILL, as a crash
    assert detail["run_rc"] == 1, detail
    s = summary(d)
    assert s["exit_code"] == 1 and s["loop"]["first_fault"] == "watchdog", s["loop"]
    sig = assert_recording_complete(d, s)
    # the plant alone (hil run) sees a silent DSP: it cannot know the process died
    assert s["ended"] == "fault" and s["cause"]["kind"] == "dsp_silent", s["cause"]
    assert s["loop"]["ticks"] == s["loop"]["ticks_planned"]
    dt = 1.0 / s["rate_hz"]
    watchdog_s = float(bridge_checks.LOW_RATE[3]) / 1e3
    safe = [e for e in events(d) if e["kind"] == "safe_state"]
    assert len(safe) == 1 and safe[0]["detail"].startswith("watchdog"), safe
    k_safe = safe[0]["tick"]
    tick = sig["tick"].astype(int)
    age_f = sig["cmd_age_ticks"]  # NaN: no command yet
    age = np.where(np.isfinite(age_f), age_f, -1).astype(int)
    echo = np.where(age >= 0, tick - age, -1)
    last_echo = int(echo.max())
    r = int(np.argmax(echo == last_echo))  # the first tick holding the last command
    late = sig["tick_late_us"] / 1e6
    # row r's command arrived by the start of tick r's processing, (r+1)*dt + late[r]; the
    # watchdog is checked at each tick start (k+1)*dt + late[k] and trips on the first one
    # more than watchdog_s after the last valid command. So in plant time the trip is at
    # most watchdog + 1 tick after r, give or take how much later tick r started than tick
    # k_safe - 1 (0 when the loop keeps its deadlines), plus one tick for the frame being
    # taken a little after the tick start.
    plant_delay_s = (k_safe - r) * dt
    slack_s = late[r] - late[k_safe - 1]
    figures = {
        "last_command_tick_echo": last_echo,
        "first_tick_holding_it": r,
        "safe_state_tick": k_safe,
        "safe_after_last_command_s": plant_delay_s,
        "tick_late_at_r_ms": 1e3 * late[r],
        "tick_late_before_trip_ms": 1e3 * late[k_safe - 1],
        "watchdog_s": watchdog_s,
        "detail": safe[0]["detail"],
        "commands_before_kill": detail["commands_before_kill"],
    }
    record_property("dsp_killed_figures", json.dumps(figures))
    print(f"dsp killed: {json.dumps(figures)}")
    assert k_safe > r, f"safe state before the last command: not the kill's doing {figures}"
    assert plant_delay_s <= watchdog_s + dt + max(0.0, slack_s) + dt + 1e-9, figures
    # safe state from k_safe on: zero torque to the end, never resumed by itself
    assert np.all(sig["safe_state"][k_safe:] == 1) and np.all(sig["safe_state"][:k_safe] == 0)
    assert np.all(sig["tau_cmd_az_nm"][k_safe:] == 0) and np.all(sig["tau_cmd_el_nm"][k_safe:] == 0)
    assert s["loop"]["reenables"] == 0


# -- 6. realtime inside the VM: figures, not judged ----------------------------------------
def test_realtime_in_the_vm_completes_and_reports_its_figures(guest, record_property):
    detail = guest.check("realtime")
    all_figures = {}
    for label, sub in detail.items():
        d = guest.dir("realtime") / label
        s = summary(d)
        # ran to its last tick; a watchdog trip from TCG's timing is a figure here, not a
        # verdict (ended "fault" since summary.json's ended matches exit_code: it read
        # "completed" beside exit code 1 before), so the run's end is what is asserted
        assert s["mode"] == "realtime" and s["ended"] in ("completed", "fault"), (label, s)
        assert s["loop"]["ticks"] == s["loop"]["ticks_planned"], (label, s["loop"]["ticks"])
        assert s["ended"] == "completed" or (s["cause"] or {}).get("kind") == "dsp_silent", (
            label, s["cause"])
        assert_recording_complete(d, s)
        loop = s["loop"]
        figures = {
            k: loop[k]
            for k in (
                "ticks",
                "overruns",
                "tick_late_us",
                "tick_work_us",
                "rtt_us",
                "commands_on_time",
                "commands_late",
                "commands_missing",
                "fraction_on_time",
                "first_fault",
                "safe_state_entries",
                "wall_time_s",
                "cpu_percent",
            )
        }
        figures.update(
            rate_args=sub["rate_args"],
            exit_code=s["exit_code"],
            run_rc=sub["run_rc"],
            dsp_rc=sub["dsp_rc"],
        )
        all_figures[label] = figures
        print(f"realtime in the VM (TCG, 1 vCPU) {label}: {json.dumps(figures)}")
    record_property("realtime_figures", json.dumps(all_figures))
