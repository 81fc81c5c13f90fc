#!/usr/bin/env python3
"""Subscribers of a served stream, as many at once as a lecture hall has: each reads the
recordings' stream of `pfclab serve` or `--serve` the way Rerun's web viewer does (gRPC-web
over HTTP/1.1, ReadMessages: the history first, then every new message), on loopback.

    serve-load.py --port GRPC_PORT [--clients 30] [--seconds 60] [--until-pid PID]
                  [--drop 1] [--drop-after-bytes 100000]

Bounded: it stops by itself after --seconds, or earlier once the process --until-pid has
ended; each client reads at most 1 GiB. --drop clients hang up mid-stream once they have
read --drop-after-bytes (a student who closes the laptop). Prints JSON: per client the
messages and bytes read, the seconds to its first and last message, and why it stopped;
and whether every client that stayed got the same messages.
"""

import argparse
import json
import os
import socket
import threading
import time

PATH = "/rerun.sdk_comms.v1alpha1.MessageProxyService/ReadMessages"
MAX_BYTES = 1 << 30


class Stopped(Exception):
    """The script's time is up."""


class Client(threading.Thread):
    def __init__(self, k, port, drop_after, stop):
        super().__init__(daemon=True)
        self.k, self.port, self.drop_after, self.stop = k, port, drop_after, stop
        self.messages = 0
        self.bytes = 0
        self.first_s = None
        self.last_s = None
        self.why = "running"

    def run(self):
        t0 = time.monotonic()
        try:
            s = socket.create_connection(("127.0.0.1", self.port), timeout=5)
            s.settimeout(0.5)
            body = b"\x00\x00\x00\x00\x00"  # one gRPC-web frame: an empty ReadMessagesRequest
            s.sendall(
                (
                    f"POST {PATH} HTTP/1.1\r\nHost: 127.0.0.1:{self.port}\r\n"
                    "Content-Type: application/grpc-web+proto\r\nAccept: application/grpc-web+proto\r\n"
                    f"X-Grpc-Web: 1\r\nOrigin: http://127.0.0.1\r\nContent-Length: {len(body)}\r\n\r\n"
                ).encode()
                + body
            )
            buf = b""
            # the response's head
            while b"\r\n\r\n" not in buf:
                buf += self._recv(s)
            head, buf = buf.split(b"\r\n\r\n", 1)
            if b" 200 " not in head.split(b"\r\n", 1)[0]:
                self.why = "refused: " + head.split(b"\r\n", 1)[0].decode(errors="replace")
                return
            chunked = b"chunked" in head.lower()
            frames = b""
            while not self.stop.is_set():
                if chunked:
                    # chunk size line, data, CRLF
                    while b"\r\n" not in buf:
                        buf += self._recv(s)
                    size_line, buf = buf.split(b"\r\n", 1)
                    n = int(size_line.split(b";")[0], 16)
                    if n == 0:
                        self.why = "stream ended"
                        return
                    while len(buf) < n + 2:
                        buf += self._recv(s)
                    frames += buf[:n]
                    buf = buf[n + 2 :]
                else:
                    frames += buf
                    buf = self._recv(s)
                # gRPC-web frames: flag byte, 4-byte length, payload
                while len(frames) >= 5:
                    n = int.from_bytes(frames[1:5], "big")
                    if len(frames) < 5 + n:
                        break
                    if frames[0] & 0x80 == 0:
                        now = time.monotonic() - t0
                        self.messages += 1
                        if self.first_s is None:
                            self.first_s = now
                        self.last_s = now
                    frames = frames[5 + n :]
                if self.drop_after and self.bytes >= self.drop_after:
                    self.why = f"hung up after {self.bytes} bytes"
                    s.close()
                    return
                if self.bytes >= MAX_BYTES:
                    self.why = "read its 1 GiB"
                    return
            self.why = "stopped"
        except Stopped:
            self.why = "stopped by the script"
        except ConnectionError as e:
            self.why = f"connection lost: {e}"
        except OSError as e:
            self.why = f"error: {e}"

    def _recv(self, s):
        while True:
            if self.stop.is_set():
                raise Stopped()
            try:
                data = s.recv(1 << 16)
            except socket.timeout:
                continue
            if not data:
                raise ConnectionError("closed by the server")
            self.bytes += len(data)
            return data


def alive(pid):
    try:
        os.kill(pid, 0)
        return True
    except OSError:
        return False


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--port", type=int, required=True, help="the gRPC port of the server")
    ap.add_argument("--clients", type=int, default=30)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--until-pid", type=int)
    ap.add_argument("--drop", type=int, default=1, help="clients that hang up mid-stream")
    ap.add_argument("--drop-after-bytes", type=int, default=100_000)
    a = ap.parse_args()
    stop = threading.Event()
    clients = [
        Client(k, a.port, a.drop_after_bytes if k < a.drop else 0, stop) for k in range(a.clients)
    ]
    t0 = time.monotonic()
    for c in clients:
        c.start()
    while time.monotonic() - t0 < a.seconds:
        if a.until_pid and not alive(a.until_pid):
            break
        time.sleep(0.2)
    # the stream never ends by itself while the server runs: stop reading, then report
    time.sleep(0.5)
    stop.set()
    for c in clients:
        c.join(timeout=5)
    per = [
        {
            "client": c.k,
            "messages": c.messages,
            "bytes": c.bytes,
            "first_message_s": None if c.first_s is None else round(c.first_s, 2),
            "last_message_s": None if c.last_s is None else round(c.last_s, 2),
            "why": c.why,
        }
        for c in clients
    ]
    stayed = [c for c in clients if c.k >= a.drop]
    counts = sorted({c.messages for c in stayed})
    print(
        json.dumps(
            {
                "clients": a.clients,
                "hung_up": a.drop,
                "seconds": round(time.monotonic() - t0, 1),
                "messages_of_those_that_stayed": counts,
                "every_one_that_stayed_got_the_same": len(counts) == 1 and counts[0] > 0,
                "per_client": per,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
