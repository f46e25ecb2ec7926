# The still patient (today's exam): no motion. T_B_A stays the identity; PHANTOM_TRUTH is
# published at 1 Hz. Motion scenarios: cpp/include/robdvt/sim/patient_motion.h documents every key.
motion: []
