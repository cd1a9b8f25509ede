"""The emulator's proxy table (thesis §3.2.2.1): which real UDP port each mesh node listens on and where
what arrives goes.

A row ``{port, peer_port, virtual_peer_port}`` of node N: the emulator listens on the real socket
127.0.0.1:``port``; a datagram that arrives there enters the simulation at N, is sent from N's virtual port
``port`` to the node owning ``virtual_peer_port`` (the node with a row whose ``port`` is that number), and
leaves there from the real socket ``virtual_peer_port`` to 127.0.0.1:``peer_port`` of that row. So replies sent
to the source address an application sees travel back through the mesh.
"""
import re
from dataclasses import dataclass

STATION = 'control_station'
NAME_PATTERN = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')


class ProxyTableError(ValueError):
    pass


@dataclass(frozen=True)
class ProxyEntry:
    port: int
    peer_port: int
    virtual_peer_port: int
    flow: str = ''


def drone_names(count):
    """The drone namespaces of a ``count``-drone mission: uav0, uav1, ..."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 0:
        raise ProxyTableError('count must be a non-negative integer, got %r' % (count,))
    return ['uav%d' % i for i in range(count)]


def default_proxy_table(drones, port_offset=0):
    """The reference's table for these drones (drone i: {5444+i, 4444+i, 3444+i}, {7300+i, 7400+i, 7200+i};
    the station {3444+i, 6444+i, 5444+i}, {7200+i, 8200+i, 7300+i}), every port shifted by ``port_offset``."""
    def entry(port, peer, virtual, flow):
        return ProxyEntry(port + port_offset, peer + port_offset, virtual + port_offset, flow)

    table = {}
    station = []
    for i, drone in enumerate(drones):
        table[drone] = [entry(5444 + i, 4444 + i, 3444 + i, '%s/control' % drone),
                        entry(7300 + i, 7400 + i, 7200 + i, '%s/images' % drone)]
        station += [entry(3444 + i, 6444 + i, 5444 + i, '%s/control' % drone),
                    entry(7200 + i, 8200 + i, 7300 + i, '%s/images' % drone)]
    table[STATION] = station
    validate(table)
    return table


def parse_proxy_table(value):
    """A table from its parameter form ``{node: [{port: .., peer_port: .., virtual_peer_port: .., flow: ..}]}``
    (``flow`` optional; a row may also be a list ``[port, peer_port, virtual_peer_port]``)."""
    if not isinstance(value, dict) or not value:
        raise ProxyTableError('the proxy table must be a non-empty mapping of node name to rows, got %r'
                              % (value,))
    table = {}
    for name, rows in value.items():
        if not isinstance(rows, (list, tuple)):
            raise ProxyTableError('rows of node %r must be a list, got %r' % (name, rows))
        table[name] = [_parse_row(name, row) for row in rows]
    table = _with_default_flows(table)
    validate(table)
    return table


def _parse_row(name, row):
    if isinstance(row, (list, tuple)) and len(row) == 3:
        row = dict(zip(('port', 'peer_port', 'virtual_peer_port'), row))
    if not isinstance(row, dict):
        raise ProxyTableError('row %r of node %r is not {port, peer_port, virtual_peer_port}' % (row, name))
    unknown = set(row) - {'port', 'peer_port', 'virtual_peer_port', 'flow'}
    missing = {'port', 'peer_port', 'virtual_peer_port'} - set(row)
    if unknown or missing:
        raise ProxyTableError('row %r of node %r: missing %s, unknown %s'
                              % (row, name, sorted(missing) or 'none', sorted(unknown) or 'none'))
    ports = []
    for key in ('port', 'peer_port', 'virtual_peer_port'):
        port = row[key]
        if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
            raise ProxyTableError('row %r of node %r: %s must be a port number 1..65535' % (row, name, key))
        ports.append(port)
    flow = row.get('flow', '')
    if not isinstance(flow, str):
        raise ProxyTableError('row %r of node %r: flow must be a string' % (row, name))
    return ProxyEntry(*ports, flow=flow)


def owners(table):
    """port -> node name owning it."""
    return {entry.port: name for name, rows in table.items() for entry in rows}


def _with_default_flows(table):
    """Rows without a flow get ``<drone>/<lower port of the pair>``, the same label in both directions."""
    owner = owners(table)
    result = {}
    for name, rows in table.items():
        result[name] = []
        for entry in rows:
            if not entry.flow:
                target = owner.get(entry.virtual_peer_port, '?')
                drone = target if name == STATION else name
                entry = ProxyEntry(entry.port, entry.peer_port, entry.virtual_peer_port,
                                   '%s/%d' % (drone, min(entry.port, entry.virtual_peer_port)))
            result[name].append(entry)
    return result


def validate(table, reserved_ports=()):
    """Raises ProxyTableError unless every node name is valid, every port is listened on once, every
    virtual_peer_port belongs to a row, and no peer_port is one of the emulator's own ports."""
    ports = {}
    for name, rows in table.items():
        if not isinstance(name, str) or not NAME_PATTERN.match(name):
            raise ProxyTableError('node name %r is not a valid name (letters, digits, _)' % (name,))
        for entry in rows:
            if entry.port in ports:
                raise ProxyTableError('port %d is listed twice (%s and %s)' % (entry.port, ports[entry.port], name))
            ports[entry.port] = name
    own = set(ports) | set(reserved_ports)
    for name, rows in table.items():
        for entry in rows:
            if entry.virtual_peer_port not in ports:
                raise ProxyTableError('node %s, port %d: no node listens on virtual_peer_port %d'
                                      % (name, entry.port, entry.virtual_peer_port))
            if entry.peer_port in own:
                raise ProxyTableError('node %s, port %d: peer_port %d is one of the emulator\'s own ports'
                                      % (name, entry.port, entry.peer_port))
    for port in reserved_ports:
        if port in ports:
            raise ProxyTableError('port %d is both a proxy port and reserved for the traces' % port)


def node_names(table):
    """The mesh nodes: the control station first, then the table's other nodes in order."""
    return [STATION] + [name for name in table if name != STATION]


def as_parameter(table):
    """The table in its parameter form (for logs and the statistics file)."""
    return {name: [dict(port=e.port, peer_port=e.peer_port, virtual_peer_port=e.virtual_peer_port, flow=e.flow)
                   for e in rows] for name, rows in table.items()}
