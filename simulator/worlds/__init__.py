"""World files shipped with the simulator (package data): ``paper.json`` is the paper's world."""
