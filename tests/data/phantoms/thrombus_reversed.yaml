# Invalid: the thrombus ends before it starts.
thrombi:
  - {from: 0.55, to: 0.40, residual_open: 0.8}
