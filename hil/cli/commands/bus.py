"""``hil bus serve``: a CAN bus shared by processes, over python-can-remote.

The server keeps one ``virtual`` channel; every node that joins with
``--interface remote --channel ws://HOST:PORT/`` gets its own connection to it, and the frames one
sends reach all the others. It listens on 127.0.0.1 unless ``--host`` says otherwise; anything
else exposes the bus, unauthenticated, to the network, and a warning on stderr says so.
``--port 0`` picks a free port; the first line printed is the channel to join. A client that
dies is one line on stderr. Runs until Ctrl-C or SIGTERM (exit code 130).
"""

from __future__ import annotations

import argparse
import sys

from hil.cli.options import checked, description


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "bus", help="serve a CAN bus to other processes (python-can-remote)",
        description=description(__doc__),
    )  # fmt: skip
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    serve = actions.add_parser("serve", help="serve a virtual channel over websockets")
    serve.add_argument(
        "--host", default="127.0.0.1",
        help="address to bind (default 127.0.0.1; 0.0.0.0 or '' opens the bus to the network, "
        "unauthenticated)",
    )  # fmt: skip
    serve.add_argument(
        "--port",
        type=checked(int, lambda v: 0 <= v <= 65535, "a TCP port 0..65535"),
        default=54701,
        help="TCP port (default 54701, 0 = any)",
    )
    serve.add_argument(
        "--channel", default="hil-remote", help="name of the virtual channel behind it"
    )
    serve.set_defaults(run=serve_bus)


def serve_bus(args: argparse.Namespace) -> int:
    import logging

    from hil.can.remote_server import BusServer, exposure
    from hil.errors import BusError

    logging.getLogger("can_remote").setLevel(logging.WARNING)

    def lost(text: str) -> None:
        print(f"hil bus serve: {text}", file=sys.stderr, flush=True)

    try:
        server = BusServer(
            args.host, args.port, lost, interface="virtual", channel=args.channel,
            preserve_timestamps=False,
        )  # fmt: skip
    except OSError as exc:
        raise BusError(f"cannot serve on {args.host}:{args.port}: {exc.strerror or exc}") from None
    host, port = server.server_address[:2]
    print(f"ws://{host}:{port}/", flush=True)
    exposed = exposure(host)
    if exposed is not None:
        print(f"hil bus serve: warning: the bus is open to the network on {exposed}, port "
              f"{port}, with no authentication: anyone who can reach it can read every frame "
              f"and send any (drive the robot); --host 127.0.0.1 keeps it on this machine",
              file=sys.stderr, flush=True)  # fmt: skip
    print(f"hil bus serve: join with --interface remote --channel ws://{host}:{port}/",
          file=sys.stderr, flush=True)  # fmt: skip
    try:  # until Ctrl-C or SIGTERM: KeyboardInterrupt, exit code 130 (hil.cli.main)
        server.serve_forever(poll_interval=0.1)
    finally:
        server.server_close()
    return 0
