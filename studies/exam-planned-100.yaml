# 100 randomised phantoms (SeedSequence([2026, k]), disjoint from the UNet's training), the
# autonomous exam on the system's own planned path, in lockstep, every 20 mm: site sensitivity
# and specificity with Wilson 95 % intervals.
benchmark: exam
name: exam-planned-100
phantoms: {default: false, random: 100}
scenarios: {mode: [autonomous]}
settings: {planned: true, site_spacing: 0.02}
pacing: lockstep
