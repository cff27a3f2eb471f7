"""Dependency graphs of a system: algebraic loops and the Gauss-Seidel order of components."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from .system import ComponentSpec, ConnectionSpec, Ref


def _variable_graph(
    components: Mapping[str, ComponentSpec], connections: Iterable[ConnectionSpec]
) -> dict[Ref, list[Ref]]:
    """Edges output -> input (connections) and input -> output (direct feedthrough)."""
    edges: dict[Ref, list[Ref]] = {}
    for cn in connections:
        edges.setdefault(cn.source, []).append(cn.target)
    for name, spec in components.items():
        for out in spec.info.outputs():
            for inp in spec.info.depends(out):
                edges.setdefault((name, inp), []).append((name, out))
    return edges


def find_algebraic_loop(
    components: Mapping[str, ComponentSpec], connections: Iterable[ConnectionSpec]
) -> list[Ref] | None:
    """A cycle of connections and direct-feedthrough dependencies, as a closed path, or None."""
    edges = _variable_graph(components, connections)
    state: dict[Ref, int] = {}  # 1: on the current path, 2: done
    path: list[Ref] = []

    def visit(node: Ref) -> list[Ref] | None:
        state[node] = 1
        path.append(node)
        for nxt in edges.get(node, ()):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for node in list(edges):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def feedthrough_order(components: Mapping[str, ComponentSpec], connections: Iterable[ConnectionSpec]) -> list[str]:
    """Components ordered so that each one comes after every component whose direct-feedthrough
    outputs feed it. Declaration order breaks ties. Raises ValueError on a cycle."""
    names = list(components)
    before: dict[str, set[str]] = {n: set() for n in names}
    for cn in connections:
        src, dst = cn.source[0], cn.target[0]
        if src != dst and components[src].info.depends(cn.source[1]):
            before[dst].add(src)
    order: list[str] = []
    placed: set[str] = set()
    while len(order) < len(names):
        ready = [n for n in names if n not in placed and before[n] <= placed]
        if not ready:
            stuck = [n for n in names if n not in placed]
            raise ValueError(f"components {', '.join(stuck)} feed each other through direct-feedthrough outputs")
        order.append(ready[0])
        placed.add(ready[0])
    return order
