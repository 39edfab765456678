# packcli: the README's two commands are `make demo` and `make test`.
PY ?= python3
CASE ?= cases/fe-amorphous-bimodal
OUT ?= results/paper
RESOLUTION ?= quick
REPLICATES ?= 2
JOBS ?= 2
CANDIDATES ?= cohesion,adhesion_eepa,rolling_resistance,wall_friction,wall_adhesion
DIAGNOSE_CANDIDATES ?= psd_width,shape,adhesion_eepa,cohesion,rolling_resistance
EFFECT ?= adhesion_eepa
AGAIN_CANDIDATES ?= psd_tails
HEAP_CANDIDATES ?= adhesion_eepa,particle_friction,rolling_resistance
# the L heap at quick is ~576 spheres whose angle scatters by ~7 deg over seeds (a no-heap draw among
# them) at seconds a run: eight of them beside the S heap's seeds (README step 4c)
CALIBRATE_OPTS ?= --replicates-at repose/0:8=8
DEM_OPTS = --resolution $(RESOLUTION) --replicates $(REPLICATES) --jobs $(JOBS)

.PHONY: demo test install install-test liggghts analytic dem loop loop-cost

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

# The validation loop on the paper case (#13; every run is cached, so a rerun only prints): the
# baseline DEM (taps to the plateau, both heaps) beside random close packing and the paper's own
# models; which effect is missing on the pure powders' tap PFs (every candidate); the geometric
# effect it names (GEOMETRY: a model file, CASE/models/baseline_psd_width.toml, swept on the taps
# only: it moves no heap); which effect is still missing with it on (AGAIN_CANDIDATES: the PSD's
# tails beyond the classes' D10-D90 cut; the contact candidates loosened both pure beds in the first
# diagnosis, and each probe of the 3-class S bed is 20-25 min); the L powder's shape on top of it
# (SHAPE_MODEL: psd_width + L as rods of aspect 2.0, the aspect measured on the L-rich beds over
# seeds, benchmarks/pure_bed_seeds.py; swept on the taps); the rods only in L's coarsest class
# (ROD_MODEL: psd_width + coarse_rods 2.0, where the paper saw them; swept on the taps); the contact EFFECT calibrated on the
# two angles of repose only, as the paper did (calibrate sweeps its Table 2 validation itself); every
# model's points as docs/results/paper-loop.csv. The S bed's two ways up together (S_MODEL: both PSDs in
# 8 classes of D0.5-D99.5 and particle friction 0.2) on the S powder alone (S_MIXTURES; a mixture's
# spheres lie 26x apart in size, and LIGGGHTS' neighbour lists make its bed take days: docs/dem.md;
# the 8:0 bed alone ran 2.85 h against a 96-min forecast, hence its own --timeout); the same S with the L
# powder as one size at its D50 (S_L_MODEL: psd_width's coarsest_powder_classes = 1, spheres 10x apart)
# over every mixture, its 8:0 bed S_MODEL's run; and that model with the L powder as rods of aspect 2.0
# (S_L_ROD_MODEL: shape on L, for the L-rich beds' overshoot; its 8:0 deck is S_L_MODEL's, the same run).
# `packcli sweep CASE --dry-run` prices each sweep first.
GEOMETRY ?= psd_width
SHAPE_MODEL ?= baseline_psd_width_shape
ROD_MODEL ?= baseline_psd_width_coarse_rods
S_MODEL ?= baseline_psd_full_friction
S_MIXTURES ?= 8:0
S_L_MODEL ?= baseline_psd_s_full_friction
S_L_ROD_MODEL ?= baseline_psd_s_shape_full_friction
LOOP_MODELS = --model dem:resolution=$(RESOLUTION) --model dem:resolution=$(RESOLUTION),model=baseline_$(GEOMETRY) \
  --model dem:resolution=$(RESOLUTION),model=$(SHAPE_MODEL) --model dem:resolution=$(RESOLUTION),model=$(ROD_MODEL) \
  --model dem:resolution=$(RESOLUTION),model=$(S_MODEL) --model dem:resolution=$(RESOLUTION),model=$(S_L_MODEL) \
  --model dem:resolution=$(RESOLUTION),model=$(S_L_ROD_MODEL) --model dem:resolution=$(RESOLUTION),model=baseline_$(EFFECT) \
  --model rcp --model table:edem --model table:desmond
loop: install
	packcli sweep $(CASE) $(DEM_OPTS)
	packcli compare $(CASE) --model dem:resolution=$(RESOLUTION) --model rcp --model table:edem --model table:desmond \
	  -o $(OUT)/loop-baseline
	packcli diagnose $(CASE) --measurements $(CASE)/subsets/pure_powders_tap.csv --candidates $(DIAGNOSE_CANDIDATES) \
	  $(DEM_OPTS) -o $(OUT)/diagnose-baseline
	packcli diagnose $(CASE) --measurements $(CASE)/subsets/pure_powders_tap_repose.csv --candidates $(HEAP_CANDIDATES) \
	  $(DEM_OPTS) -o $(OUT)/diagnose-heaps
	packcli sweep $(CASE) --model baseline_$(GEOMETRY) --experiments tap $(DEM_OPTS)
	packcli diagnose $(CASE) --model baseline_$(GEOMETRY) --measurements $(CASE)/subsets/pure_powders_tap.csv \
	  --candidates $(AGAIN_CANDIDATES) $(DEM_OPTS) -o $(OUT)/diagnose-$(GEOMETRY)
	packcli sweep $(CASE) --model $(SHAPE_MODEL) --experiments tap $(DEM_OPTS)
	packcli sweep $(CASE) --model $(ROD_MODEL) --experiments tap $(DEM_OPTS)
	packcli sweep $(CASE) --model $(S_MODEL) --experiments tap --mixtures $(S_MIXTURES) $(DEM_OPTS) --timeout 14400
	packcli sweep $(CASE) --model $(S_L_MODEL) --experiments tap $(DEM_OPTS) --timeout 14400
	packcli sweep $(CASE) --model $(S_L_ROD_MODEL) --experiments tap $(DEM_OPTS) --timeout 14400
	packcli calibrate $(CASE) --add $(EFFECT) --on repose_deg $(DEM_OPTS) $(CALIBRATE_OPTS)
	packcli compare $(CASE) $(LOOP_MODELS) -o $(OUT)/loop
	cp $(OUT)/loop/points.csv docs/results/paper-loop.csv
	packcli history $(CASE)
	packcli report $(CASE)

# What `make loop` would run, priced and not run (every DEM step with a dry run; the steps run one
# after another, so their forecasts add). The diagnoses price their first queue, the least they
# cost; calibrate prices its first sweep and the others at its price (their values follow its answer).
loop-cost: install
	packcli sweep $(CASE) $(DEM_OPTS) --dry-run
	packcli diagnose $(CASE) --measurements $(CASE)/subsets/pure_powders_tap.csv --candidates $(DIAGNOSE_CANDIDATES) \
	  $(DEM_OPTS) --dry-run
	packcli diagnose $(CASE) --measurements $(CASE)/subsets/pure_powders_tap_repose.csv --candidates $(HEAP_CANDIDATES) \
	  $(DEM_OPTS) --dry-run
	packcli sweep $(CASE) --model baseline_$(GEOMETRY) --experiments tap $(DEM_OPTS) --dry-run
	packcli diagnose $(CASE) --model baseline_$(GEOMETRY) --measurements $(CASE)/subsets/pure_powders_tap.csv \
	  --candidates $(AGAIN_CANDIDATES) $(DEM_OPTS) --dry-run
	packcli sweep $(CASE) --model $(SHAPE_MODEL) --experiments tap $(DEM_OPTS) --dry-run
	packcli sweep $(CASE) --model $(ROD_MODEL) --experiments tap $(DEM_OPTS) --dry-run
	packcli sweep $(CASE) --model $(S_MODEL) --experiments tap --mixtures $(S_MIXTURES) $(DEM_OPTS) --timeout 14400 --dry-run
	packcli sweep $(CASE) --model $(S_L_MODEL) --experiments tap $(DEM_OPTS) --timeout 14400 --dry-run
	packcli sweep $(CASE) --model $(S_L_ROD_MODEL) --experiments tap $(DEM_OPTS) --timeout 14400 --dry-run
	packcli calibrate $(CASE) --add $(EFFECT) --on repose_deg $(DEM_OPTS) $(CALIBRATE_OPTS) --dry-run

demo: analytic dem

test: install-test
	$(PY) -m pytest -q
