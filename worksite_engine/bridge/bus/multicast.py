"""udp_multicast with one bus per group and no echoes: python-can's wire format, two fixes (issue 26, items 11 and 13).

python-can's ``udp_multicast`` binds every bus to the same port on any address. Linux then hands a socket
every datagram for that port of *every* group any socket on the host has joined (``IP_MULTICAST_ALL``
is on by default), so a vehicle on 239.74.163.51 heard, and answered, a transfer on .52. Here the
receiving socket turns ``IP_MULTICAST_ALL`` off: it hears only the group it joined itself.

It also sends and receives on one socket, with multicast loopback on (needed for the other processes
on the host), so a node hears each of its own frames back: its log held every sent frame twice and its
protocol logic saw its own address claims. Here frames go out from a socket of their own, on a port
the kernel gives it, and a datagram from that port is the bus's own echo and is dropped.

The datagrams are python-can's (msgpack of the message, same group and port), so a stock python-can
``udp_multicast`` node on the same group talks with this one.
"""

from __future__ import annotations

import socket
import struct
from typing import Any

import can
from can.interfaces.udp_multicast import UdpMulticastBus
from can.interfaces.udp_multicast.bus import GeneralPurposeUdpMulticastBus
from can.interfaces.udp_multicast.utils import pack_message, unpack_message

# Linux's values (include/uapi/linux/in.h, in6.h); Python names the IPv4 one only from 3.12 on some builds.
IP_MULTICAST_ALL = getattr(socket, "IP_MULTICAST_ALL", 49)
IPV6_MULTICAST_ALL = 29


class _GroupSockets(GeneralPurposeUdpMulticastBus):
    """python-can's multicast sockets, receiving only their own group and sending from a port of their own."""

    def _create_socket(self, address_family: socket.AddressFamily) -> socket.socket:
        sock = super()._create_socket(address_family)
        try:
            if self.ip_version == 4:
                sock.setsockopt(socket.IPPROTO_IP, IP_MULTICAST_ALL, 0)
            else:
                sock.setsockopt(socket.IPPROTO_IPV6, IPV6_MULTICAST_ALL, 0)
        except OSError as exc:  # not Linux: there a socket hears only the groups it joined anyway
            if exc.errno not in (92, 22):  # ENOPROTOOPT, EINVAL
                sock.close()
                raise
        self._sender = socket.socket(address_family, socket.SOCK_DGRAM)
        hops = struct.pack("@I", self.hop_limit)
        if self.ip_version == 4:
            self._sender.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, hops)
        else:
            self._sender.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_MULTICAST_HOPS, hops)
        self._sender.bind(("", 0))
        self.sender_port = int(self._sender.getsockname()[1])
        return sock

    def send(self, data: bytes, timeout: float | None = None) -> None:
        self._sender.settimeout(timeout)
        try:
            if self._sender.sendto(data, (self.group, self.port)) < len(data):
                raise can.CanTimeoutError()
        except TimeoutError:
            raise can.CanTimeoutError() from None
        except OSError as exc:
            raise can.CanOperationError(f"failed to send via socket: {exc.strerror}", exc.errno) from exc

    def shutdown(self) -> None:
        self._sender.close()
        super().shutdown()


class GroupMulticastBus(UdpMulticastBus):
    """``udp_multicast`` that hears only its own channel (group) and never its own frames."""

    def __init__(self, channel: str, port: int = 43113, hop_limit: int = 1, **kwargs: Any) -> None:
        super().__init__(channel, port, hop_limit, **kwargs)
        self._multicast.shutdown()  # python-can's socket pair, replaced by the group's own
        self._sockets = _GroupSockets(channel, port, hop_limit)
        self._multicast = self._sockets
        self.echoes_dropped = 0

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        result = self._multicast.recv(timeout)
        if not result:
            return None, False
        data, sender, timestamp = result
        if sender[1] == self._sockets.sender_port:
            self.echoes_dropped += 1
            return None, False
        try:
            message = unpack_message(data, replace={"timestamp": timestamp}, check=True)
        except Exception as exc:  # python-can's own recv turns any unpacking failure into this error too
            raise can.CanOperationError("could not unpack received message") from exc
        return message, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._multicast.send(pack_message(msg), timeout)
