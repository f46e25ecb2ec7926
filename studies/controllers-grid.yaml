# The paper's controller grid (what `robdvt bench controllers` runs): 5 controllers × 3 forces ×
# 3 speeds on the default phantom and 5 randomised ones × 3 sensor seeds, plus the target cell's
# 10 seeds and the paper-landing runs (878 --fast sweeps, one CPU each).
benchmark: controllers
name: controllers-grid
phantoms: {default: true, random: 5}
sensor_seeds: 3
