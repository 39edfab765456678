# packcli: the README's two commands are `make demo` and `make test`.
PY ?= python3
CASE ?= cases/fe-amorphous-bimodal
OUT ?= results/paper
RESOLUTION ?= default
JOBS ?= 2

.PHONY: demo test install install-test liggghts analytic dem

# LIGGGHTS from Debian (needs root for apt-get); recommends (paraview) are not needed
liggghts:
	@command -v liggghts >/dev/null 2>&1 || { \
	  echo "installing LIGGGHTS (Debian package liggghts)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends liggghts; }

install: liggghts
	$(PY) -m pip install -q -e .

install-test: liggghts
	$(PY) -m pip install -q -e '.[test]'

# The analytic part of the main job: PSDs, every analytic model and the paper's tables vs Table 2
analytic: install
	packcli check $(CASE)
	packcli psd $(CASE)
	packcli compare $(CASE) --model desmond:moments=table --model desmond --model lpm --model cpm \
	  --model cpm:classes=8 --model table:edem -o $(OUT)/analytic
	packcli magnetic $(CASE)

# The DEM part: sweep the paper case (cached runs) and hold it against the measurements
dem: install
	packcli sweep $(CASE) --resolution $(RESOLUTION) --jobs $(JOBS)
	packcli compare $(CASE) --model dem:resolution=$(RESOLUTION) --model cpm:classes=8 --model table:edem \
	  -o $(OUT)/dem-$(RESOLUTION)

demo: analytic dem

test: install-test
	$(PY) -m pytest -q
