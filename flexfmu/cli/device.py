"""`flexfmu device MODEL --port P`: serve a model over UDP for a UdpGateway FMU, as a rig would."""

from __future__ import annotations

import argparse

from .common import EXIT_OK, port


def add(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("device", parents=[common], help="serve a model over UDP for a UdpGateway FMU, as a rig would")
    p.add_argument("model", help="model name, e.g. sensor")
    p.add_argument("--port", type=port, required=True, help="UDP port to serve on (a UdpGateway's device_port)")
    p.add_argument(
        "--key-file",
        help="file holding a key shared with the gateways: every datagram is then "
        "authenticated (default: $FLEXFMU_DEVICE_KEY, else none)",
    )
    p.add_argument("--max-step", type=float, default=1.0, help="longest STEP a client may ask, s (default 1)")
    p.add_argument("--max-saves", type=int, default=16, help="saved states a client may keep (default 16)")
    p.add_argument("--max-clients", type=int, default=64, help="clients served at once (default 64)")
    p.add_argument(
        "--idle-timeout",
        type=float,
        default=300.0,
        help="s without a datagram after which a client is dropped (default 300)",
    )
    p.add_argument("--address", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    from ..gateway.device import DEVICE_KEY_VARIABLE, Limits, serve
    from ..gateway.protocol import load_key
    from ..master.errors import InputError, Problem

    try:
        key = load_key(args.key_file, DEVICE_KEY_VARIABLE)
    except ValueError as e:
        raise InputError(Problem("command line", "--key-file", str(e), "give a file holding the shared key")) from None
    limits = Limits(args.max_step, args.max_saves, args.max_clients, args.idle_timeout)
    try:
        serve(args.model, args.port, args.address, key=key, limits=limits)
    except KeyboardInterrupt:
        pass
    except OSError as e:  # bind: the port is taken, or the address is not this machine's
        raise InputError(
            Problem(
                f"udp://{args.address}:{args.port}",
                "--port/--address",
                f"cannot listen there: {e.strerror}",
                "choose a free --port (or stop what uses it) and an --address of this machine",
            )
        ) from None
    return EXIT_OK
