"""Distributed data association over the range-limited switching graph (issue 7).

Source: 000_591438af36df7527.txt, "Multi-Robot Systems" and "Distributed Data Association".

Modules: ``matching`` (local association A_ij with link errors), ``propagation`` (rows of the
powers of the adjacency matrix, asynchronous, and the acknowledged update log), ``detection``
(inconsistent features), ``trees`` and ``max_error_cut`` (the two resolutions), ``views``
(what a robot knows of a component, confirmation and termination, resolution of a view),
``labels`` (feature keys and global labels), ``messages``, ``node`` (the protocol state machine),
``behaviour`` (the ``data_association`` behaviour), ``oracle`` (the centralised networkx baseline
used by tests and benchmarks) and ``offline`` (random instances and a message-passing runner over
the framework's router, fixed or switching graphs, latency and loss).
"""
