# A small --fast grid for timing the runner (1 vs 2 workers): the proposed and the constrained
# law at every force at 30 mm/s on the default phantom, 2 sensor seeds (12 sweeps).
benchmark: controllers
name: controllers-fast-12
phantoms: {default: true, random: 0}
sensor_seeds: 2
controllers: [proposed, constrained]
grid: {speed: [0.03]}
settings: {extras: false}
