"""The graph across hosts: network namespaces joined by veth links (pkg_common.hosts), UDP
only. These tests need root and iproute2's `ip netns`; without them they fail and say so."""

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from mcap.reader import make_reader
from pkg_common.domains import shm_ports
from pkg_common.hosts import HostNetwork, ours, require_netns
from rostest_util import wait_until

ROOT = Path(__file__).resolve().parents[2]
PROBE = ROOT / "pkg_common" / "test" / "outside_probe.py"  # with '-': the environment's own
STEPS = 2000


@pytest.fixture(autouse=True)
def _needs_netns():
    require_netns()  # raises HostsError naming what is missing: a failure, never a skip


def experiment(out, *args, env=None, timeout=240):
    return subprocess.Popen(
        ["bash", str(ROOT / "scripts" / "run_experiment.sh"), "--scenario",
         "friction_disturbance", "--law", "fpt_svd", "--duration", str(STEPS / 1000), "--out",
         str(out), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, **(env or {})})


def messages(bag: Path) -> dict:
    """topic -> [serialized message], read by mcap's own reader, file by file."""
    found = {}
    for path in sorted(bag.glob("*.mcap")):
        with open(path, "rb") as handle:
            for _, channel, message in make_reader(handle).iter_messages():
                found.setdefault(channel.topic, []).append(message.data)
    return found


def test_lockstep_across_three_hosts_records_the_one_host_bag_bit_for_bit(ros_domain,
                                                                          tmp_path):
    one = experiment(tmp_path / "one_host")
    out, err = one.communicate(timeout=240)
    assert one.returncode == 0, err
    seen_shm = []
    spread = experiment(tmp_path / "three_hosts", "--hosts",
                        "plant+recorder,controller,disturbance")
    # shared memory is a file in /dev/shm for every participant that opens it: none may
    watcher = threading.Thread(target=lambda: [seen_shm.extend(shm_ports(ros_domain))
                                               for _ in iter(lambda: spread.poll() is None,
                                                             False)], daemon=True)
    watcher.start()
    out, err = spread.communicate(timeout=240)
    watcher.join(timeout=10)
    assert spread.returncode == 0, err
    assert "experiment: ok" in err and "UDP only" in err, err
    assert not seen_shm, f"shared memory opened across hosts: {sorted(set(seen_shm))}"
    alone, across = messages(tmp_path / "one_host"), messages(tmp_path / "three_hosts")
    for topic in ("/joint_states", "/joint_commands", "/disturbance", "/plant/friction"):
        assert across[topic] == alone[topic], topic
    assert len(across["/joint_commands"]) >= STEPS
    # every state and every command crossed a wire: the controller's host got each state
    # and sent each command over its eth0, and so did the disturbance's
    wires = {h["nodes"][0]: h["eth0"] for h in
             json.loads((tmp_path / "three_hosts" / "logs" / "hosts.json").read_text())}
    for node in ("controller", "disturbance"):
        assert wires[node]["rx"]["packets"] >= STEPS and wires[node]["tx"]["packets"] >= STEPS
    assert not [n for n in ours() if n.split("-")[1] == str(spread.pid)], "namespaces left"


def probe(host, seconds: float, **variables) -> tuple[int, str]:
    """outside_probe.py in ``host``, plain rclpy with these ROS 2 variables only."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                        "ROS_STATIC_PEERS")} | variables
    done = subprocess.run(host.command([sys.executable, str(PROBE), "-", str(seconds)]),
                          capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    heard, nodes = done.stdout.split(";")
    return int(heard), nodes.strip()


def realtime_plant(host, **variables) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    return subprocess.Popen(host.command(
        [sys.executable, "-m", "pkg_plant.plant_node", "--ros-args", "-p", "sync:=realtime",
         "-p", "min_subscribers:=0", "-p", "duration:=30.0"]),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env=env | {"PYTHONUNBUFFERED": "1"} | variables)


def stop(proc: subprocess.Popen) -> str:
    proc.terminate()
    out, _ = proc.communicate(timeout=30)
    return out


def test_a_host_on_no_shared_network_finds_nothing_where_a_joined_one_hears_the_plant(
        ros_domain):
    with HostNetwork(2, label="joined") as net, HostNetwork(1, joined=False,
                                                            label="apart") as apart:
        plant = realtime_plant(net.hosts[0], ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
        try:
            heard, nodes = probe(net.hosts[1], 4.0, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
            assert heard > 0 and "plant" in nodes, (heard, nodes)
            # same subnet and address plan, same domain, but no wire to the others
            assert probe(apart.hosts[0], 4.0, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET") == (
                0, "[]")
        finally:
            stop(plant)


def test_opening_the_graph_to_other_hosts_is_explicit(ros_domain):
    """The lab's default (LOCALHOST, loopback sockets) is not reached from the next host even
    by a peer that names its address; ROS_STATIC_PEERS, the ROS 2 variable, opens it."""
    with HostNetwork(2, label="peers") as net:
        plant_host, other = net.hosts
        towards_plant = {"ROS_STATIC_PEERS": plant_host.address}
        plant = realtime_plant(plant_host, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        try:
            assert probe(other, 4.0, **towards_plant) == (0, "[]")
            # the control: the plant was there all along, heard on its own host
            heard, nodes = probe(plant_host, 4.0, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
            assert heard > 0 and "plant" in nodes, (heard, nodes)
        finally:
            stop(plant)
        plant = realtime_plant(plant_host, ROS_STATIC_PEERS=other.address)
        try:
            heard, nodes = probe(other, 4.0, **towards_plant)
            assert heard > 0 and "plant" in nodes, (heard, nodes)
        finally:
            stop(plant)


def test_hosts_without_ip_fail_with_what_they_need(tmp_path):
    venv_bin = Path(sys.executable).parent
    env = {**os.environ, "PATH": f"{venv_bin}:/usr/bin:/bin"}
    if any((Path(d) / "ip").exists() for d in ("/usr/bin", "/bin")):
        env["PATH"] = str(venv_bin)  # `ip` where bash and python are: keep only the venv
    done = subprocess.run(
        [sys.executable, "-m", "pkg_bringup.experiment", "--scenario", "friction", "--law",
         "fpt_svd", "--duration", "0.1", "--out", str(tmp_path / "run"), "--hosts", "2"],
        capture_output=True, text=True, timeout=60, env=env)
    assert done.returncode == 2, done.stderr
    assert "iproute2" in done.stderr and "ip netns" in done.stderr, done.stderr
    assert not (tmp_path / "run").exists()


def test_the_commands_printed_for_real_machines_run_the_graph_across_hosts(ros_domain,
                                                                           tmp_path):
    """``--print-commands``, each machine's lines typed into a shell on that host."""
    import signal

    printed = subprocess.run(
        ["bash", str(ROOT / "scripts" / "run_experiment.sh"), "--scenario",
         "friction_disturbance", "--law", "fpt_svd", "--duration", "1", "--domain",
         str(ros_domain), "--out", str(tmp_path / "bag"), "--print-commands"],
        capture_output=True, text=True, timeout=60)
    assert printed.returncode == 0, printed.stderr
    blocks = {}
    for line in printed.stdout.splitlines():
        if line.startswith("# machine "):
            current = blocks.setdefault(int(line.split()[2].rstrip(":")), [])
        elif not line.startswith("#"):
            current.append(line)
    assert sorted(blocks) == [1, 2, 3] and "plant_node" in blocks[1][-1]
    env = {k: v for k, v in os.environ.items()
           if k not in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                        "FASTRTPS_DEFAULT_PROFILES_FILE")}
    env["PATH"] = f"{Path(sys.executable).parent}:{env['PATH']}"
    with HostNetwork(3, label="typed") as net:
        def shell(i, then=""):
            with open(tmp_path / f"machine{i}.log", "w") as log:  # not a pipe: the
                return subprocess.Popen(net.hosts[i - 1].command(  # background nodes hold it
                    ["bash", "-c", "\n".join(blocks[i]) + then]), cwd=ROOT, env=env,
                    stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        sessions = [shell(2, "\nwait"), shell(3, "\nwait")]
        sessions.append(shell(1))  # the recorder in the background, the plant in front
        try:
            assert sessions[-1].wait(timeout=120) == 0, (tmp_path / "machine1.log").read_text()
        finally:
            for proc in sessions:  # kill -INT on each machine, the recorder last
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
            for proc in sessions:
                proc.wait(timeout=30)
            wait_until(lambda: not any(_group_alive(p.pid) for p in sessions), 30,
                       "every node stopped")
    found = messages(tmp_path / "bag")
    assert len(found["/joint_states"]) == 1000 and len(found["/disturbance"]) == 1001
    assert "closed" in (tmp_path / "machine1.log").read_text()


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True
