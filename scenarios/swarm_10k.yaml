# heading_consensus at scale: 10,000 robots in one process, at the density of the 12-robot
# scenario (a third of a robot per square metre: about 9 neighbours in the 3 m range), so the cost
# per robot is that of the small swarm. The group is stepped by the behaviour's batched step
# (agents/base.py, step_batch) and its messages routed in columns (comms/router.py): the same bits
# as stepping each robot alone. `swarm bench scale` measures it against the bare numpy kernel.
# Variants by --set:
#   smaller or larger:  --set agents[0].count=1000 (keep the density: scale init.random low/high by sqrt(count))
#   loss and latency:   --set comms.loss=0.2 --set comms.latency=1
#   the live view:      swarm run swarm_10k --view (robots as instanced meshes, graph edges thinned)
name: swarm_10k
description: ten thousand robots in one process align their headings
source: consensus on headings (heading_consensus) at 10,000 robots; the scale of ARGoS-style studies
runtime_s: 25
seed: 0
sim: {dt: 0.1, steps: 300, executor: inprocess}
world:
  bounds: [-90, 90, -90, 90]
comms: {range: 3.0, loss: 0.0, latency: 0}
agents:
  - group: robot
    count: 10000
    body: {kind: unicycle, v_max: 1.0, w_max: 2.0}
    sensors:
      compass: {noise: 0.0}
    behaviour: heading_consensus
    params: {K: 0.3, v: 0.1}
    init:
      random: {low: [-86.6, -86.6, -3.14159], high: [86.6, 86.6, 3.14159], min_separation: 0.3}
metrics: [heading_spread, components, messages_delivered]
goal: {components: "<= 200"}   # the range graph keeps the swarm in few pieces (swarm.verdict)
record: {every: 10, flush_every: 10}
view: {trail: 0, speed: 0}
env: {unavailable: "10,000 agents: PettingZoo's per-agent dicts and spaces; learn on heading_consensus (--set agents[0].count=...)"}
