"""`flexfmu device MODEL --port P`: serve a model over UDP as a rig would: for a UdpGateway FMU
(--protocol fxg2, flexfmu's own, the default) or as a DCP 1.0 slave (--protocol dcp) for a
DcpGateway FMU or any DCP master."""

from __future__ import annotations

import argparse
from fractions import Fraction

from .common import EXIT_OK, port


def add(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "device",
        parents=[common],
        help="serve a model over UDP as a rig would: for a UdpGateway FMU (fxg2) or as a DCP slave (dcp)",
    )
    p.add_argument("model", help="model name, e.g. sensor (with --protocol dcp also a co-simulation FMU's path)")
    p.add_argument(
        "--protocol",
        choices=("fxg2", "dcp"),
        default="fxg2",
        help="fxg2: flexfmu's datagrams, for a UdpGateway, with an optional key (default); dcp: DCP 1.0 over "
        "UDP_IPv4, NRT and SRT, for a DcpGateway or any DCP master (no authentication)",
    )
    p.add_argument(
        "--port",
        type=port,
        help="UDP port to serve on (fxg2: required, a UdpGateway's device_port; dcp: the control port, default 8080)",
    )
    p.add_argument(
        "--resolution",
        help="dcp: the slave's time resolution, s, e.g. 1/300 (default: the model's fixed step, else 1/1000); "
        "a master's step must be a whole number of it",
    )
    p.add_argument(
        "--uuid",
        help="dcp: the slave's uuid, as a master's description of it gives (default: one derived from the model's name)",
    )
    p.add_argument(
        "--heartbeat",
        type=float,
        default=2.0,
        help="dcp: the longest a master may stay silent, s, before the slave goes to its error states and then "
        "back to ALIVE (default 2; 0: no heartbeat)",
    )
    p.add_argument(
        "--dcpx", help="dcp: where to write the slave description (default: <Model>.dcpx in the current folder)"
    )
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
    from ..importer.errors import InputError, Problem

    if args.protocol == "dcp":
        return _dcp(args)
    from ..gateway.device import DEVICE_KEY_VARIABLE, Limits, serve
    from ..gateway.protocol import load_key

    if args.port is None:
        raise InputError(Problem("command line", "--port", "not given", "give the UDP port to serve on"))
    if args.dcpx:
        raise InputError(
            Problem("command line", "--dcpx", "given with --protocol fxg2", "--dcpx is for --protocol dcp")
        )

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


def _dcp(args: argparse.Namespace) -> int:
    from ..dcp.server import serve
    from ..importer.errors import InputError, Problem

    if args.key_file:
        raise InputError(
            Problem(
                "command line",
                "--key-file",
                "given with --protocol dcp",
                "DCP 1.0 has no authentication: use --protocol fxg2 with a key on an untrusted network",
            )
        )
    if args.uuid:
        import uuid

        try:
            uuid.UUID(args.uuid)
        except ValueError:
            raise InputError(
                Problem("command line", "--uuid", f"{args.uuid!r} is not a UUID", "give one as 8-4-4-4-12 hex digits")
            ) from None
    port_ = 8080 if args.port is None else args.port
    resolution = None
    if args.resolution:
        try:
            resolution = Fraction(args.resolution)
        except (ValueError, ZeroDivisionError):
            resolution = None
        if resolution is None or resolution <= 0:
            raise InputError(
                Problem("command line", "--resolution", f"{args.resolution!r}", "give a time > 0, e.g. 0.002 or 1/300")
            )
    try:
        serve(
            args.model,
            port_,
            args.address,
            args.dcpx,
            heartbeat=args.heartbeat if args.heartbeat > 0 else None,
            resolution=resolution,
            uuid=args.uuid,
        )
    except KeyboardInterrupt:
        pass
    except ValueError as e:
        raise InputError(Problem(args.model, "MODEL", str(e), "give a model name or a co-simulation FMU")) from None
    except OSError as e:
        raise InputError(
            Problem(
                f"udp://{args.address}:{port_}",
                "--port/--address",
                f"cannot listen there: {e.strerror}",
                "choose a free --port (or stop what uses it) and an --address of this machine",
            )
        ) from None
    return EXIT_OK
