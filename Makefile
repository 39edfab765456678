# packcli: the README's two commands are `make demo` and `make test`.
PY ?= python3
CASE ?= cases/fe-amorphous-bimodal
OUT ?= results/paper

.PHONY: demo test install install-test

install:
	$(PY) -m pip install -q -e .

install-test:
	$(PY) -m pip install -q -e '.[test]'

# The main job on the bundled paper case: the analytic models and the paper's own tables
# against Table 2 and the angles of repose; figures and tables land in $(OUT).
demo: install
	packcli check $(CASE)
	packcli psd $(CASE)
	packcli compare $(CASE) --model desmond:moments=table --model desmond --model lpm --model cpm --model cpm:classes=8 --model table:edem -o $(OUT)
	packcli magnetic $(CASE)

test: install-test
	$(PY) -m pytest -q
