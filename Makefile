# packcli: the README's two commands are `make demo` and `make test`.
PY ?= python3
CASE ?= cases/fe-amorphous-bimodal
OUT ?= results/paper
RESOLUTION ?= quick
REPLICATES ?= 2
JOBS ?= 2
CANDIDATES ?= cohesion,adhesion_eepa,rolling_resistance,wall_friction,wall_adhesion
EFFECT ?= adhesion_eepa
DEM_OPTS = --resolution $(RESOLUTION) --replicates $(REPLICATES) --jobs $(JOBS)

.PHONY: demo test install install-test liggghts analytic dem loop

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
	  --model cpm:classes=8 --model table:edem --model rcp --model rcp:cut=10/90 -o $(OUT)/analytic
	packcli magnetic $(CASE)

# The DEM part: sweep the paper case (cached runs) and hold it against the measurements
dem: install
	packcli sweep $(CASE) $(DEM_OPTS)
	packcli compare $(CASE) --model dem:resolution=$(RESOLUTION) --model cpm:classes=8 --model table:edem \
	  -o $(OUT)/dem-$(RESOLUTION)

# The validation loop on the paper case (about two hours on 2 cores; every run is cached): which
# effect is missing, EFFECT calibrated on the two angles of repose only, Table 2 before and after
loop: dem
	packcli diagnose $(CASE) --candidates $(CANDIDATES) $(DEM_OPTS) -o $(CASE)/results/diagnose-baseline-$(RESOLUTION)
	packcli calibrate $(CASE) --add $(EFFECT) --on repose_deg $(DEM_OPTS)
	packcli compare $(CASE) --model dem:resolution=$(RESOLUTION) \
	  --model dem:resolution=$(RESOLUTION),model=baseline_$(EFFECT) --model table:edem --model table:desmond \
	  -o $(OUT)/loop
	packcli report $(CASE)

demo: analytic dem

test: install-test
	$(PY) -m pytest -q
