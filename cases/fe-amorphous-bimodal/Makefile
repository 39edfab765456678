# packcli steps as make targets with real file dependencies: `make -j2` reruns only what changed.
# (the DEM sweep also caches every run by content hash, so a changed case.toml reruns only the
# runs it changes)
#
#   make -C cases/fe-amorphous-bimodal -j2            analytic comparison and DEM sweep, in parallel
#   make -C cases/fe-amorphous-bimodal RESOLUTION=quick
PACKCLI ?= packcli
RESOLUTION ?= default
JOBS ?= 1
INPUTS := case.toml measurements.csv $(wildcard reference/*.csv)
DEM := results/dem/baseline/$(RESOLUTION)/results.csv

all: results/compare-analytic/metrics.json results/compare-dem-$(RESOLUTION)/metrics.json

results/compare-analytic/metrics.json: $(INPUTS)
	$(PACKCLI) compare . --model desmond:moments=table --model lpm --model cpm:classes=8 --model table:edem \
	  -o results/compare-analytic --no-plot > /dev/null

$(DEM): case.toml
	$(PACKCLI) sweep . --resolution $(RESOLUTION) --jobs $(JOBS) --quiet

results/compare-dem-$(RESOLUTION)/metrics.json: $(DEM) measurements.csv
	$(PACKCLI) compare . --model dem:resolution=$(RESOLUTION) -o results/compare-dem-$(RESOLUTION) > /dev/null

clean-compare:
	rm -rf results/compare-*

.PHONY: all clean-compare
