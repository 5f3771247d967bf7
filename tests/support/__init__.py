"""Helpers the tests and benchmarks share (harnesses, fake nodes, rigs, small unit models);
test files hold only tests. docs/CONTRIBUTING.md, Tests, says what goes where."""
