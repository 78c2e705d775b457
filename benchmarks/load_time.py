"""How long loading a contest instance takes, phase by phase.

Prints the wall time and the CPU time (steadier on a shared machine) of ``open_instance``
(archive read + PNML parse + build) for each instance given, best of ``--repeat`` runs, and
the time ``defusedxml`` takes to parse the XML alone. Run it
against another tree to compare (the machine is shared: compare runs made together)::

    M=tests/data/mcc/ServersAndClients-PT-100160.tgz
    PYTHONPATH=$PWD python benchmarks/load_time.py $M
    PYTHONPATH=/work/main python benchmarks/load_time.py $M
"""

from __future__ import annotations

import argparse
import time

import defusedxml.ElementTree as SafeET

from petrictl.analysis.mcc import _from_tgz, open_instance


def main() -> None:
    """Time each instance and print one line per instance."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("instances", nargs="+")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    for path in args.instances:
        load, cpu, xml = [], [], []
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            inst = open_instance(path)
            load.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            data = _from_tgz(__import__("pathlib").Path(path))["model.pnml"] \
                if path.endswith(".tgz") else None
            if data is not None:
                t0 = time.perf_counter()
                SafeET.fromstring(data)
                xml.append(time.perf_counter() - t0)
        xml_text = f", XML parse alone {min(xml):.2f} s" if xml else ""
        print(f"{inst.name}: {inst.net.n_places} places, {inst.net.n_transitions} "
              f"transitions, {inst.net.n_arcs} arcs: load best {min(load):.2f} s, "
              f"worst {max(load):.2f} s of {args.repeat}; CPU best {min(cpu):.2f} s{xml_text}")


if __name__ == "__main__":
    main()
