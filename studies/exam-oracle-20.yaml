# What `robdvt bench exam --phantoms 20 --repeats 3 --site-spacing 0.02` runs, as a study:
# 20 randomised phantoms along their oracle paths, the first 3 again with other sensor noise.
benchmark: exam
name: exam-oracle-20
phantoms: {default: false, random: 20}
scenarios: {mode: [autonomous]}
settings: {site_spacing: 0.02, repeats: 3}
pacing: lockstep
