# The two commands of the README: `make fly` and `make test`. Both set up first.
.PHONY: setup fly test lint bench
setup:
	./scripts/setup.sh
fly: setup
	.venv/bin/noe fly
test: setup
	.venv/bin/ruff check src tests benchmarks
	.venv/bin/ruff format --check src tests benchmarks
	.venv/bin/python -m pytest -n 2 -q
lint: setup
	.venv/bin/ruff check src tests benchmarks
	.venv/bin/ruff format --check src tests benchmarks
bench: setup
	.venv/bin/python -m benchmarks
