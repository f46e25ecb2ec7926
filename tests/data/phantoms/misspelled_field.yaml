# Invalid: 'lenght' is not a field of arm.
arm:
  lenght: 0.30
