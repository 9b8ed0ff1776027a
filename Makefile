# Two commands from a fresh clone: `make bench` (the main job) and `make test`; `make docs` builds the site.
# Each creates .venv and installs what it needs into it: `bench` the runtime (the project's dependencies),
# `test` adds the dev extra, `docs` the docs extra (one stamp file per set, so none reinstalls another). TORCH_SPEC picks the torch wheel installed
# first: the default is the CPU build that lies on this project's machines; elsewhere use e.g.
# `make test TORCH_SPEC="torch --index-url https://download.pytorch.org/whl/cpu"` or your own.
PYTHON ?= python3
VENV ?= .venv
TORCH_SPEC ?= torch==2.13.0
PY := $(VENV)/bin/python

.PHONY: install install-dev install-docs install-sbx test docs results bench paper train lint clean mutate leaderboard tune-learners

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet $(TORCH_SPEC)
	$(PY) -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-%: $(VENV)/.installed
	$(PY) -m pip install --quiet -e ".[$*]"
	touch $@

install: $(VENV)/.installed
install-dev: $(VENV)/.installed-dev
install-docs: $(VENV)/.installed-docs

lint: install-dev
	$(PY) -m ruff check .

# Line and branch coverage of the six packages ([tool.coverage] in pyproject.toml), printed, no threshold.
test: lint
	$(PY) -m pytest -q --cov --cov-report=term

bench: install
	$(VENV)/bin/wmr bench

# The documentation site (mkdocs.yml; docs_dir docs/) into site/; --strict: every warning, a broken link included, fails.
docs: install-docs
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

# The model-predictive agents (opt-in) and the tuned laws they are compared with on the MPC page (docs/mpc.md).
MPC_SET = mpc,mpc-tuned,mpc-oracle,bsmc-tuned,stsmc-tuned,fsmc-tuned

# The default run's agents (the classical laws with their paper and tuned gains, the learned ones), and the stressor sweeps'
# and the realistic env's additions: the laws fed the observation predicted over the delay and the real loop's learned
# agent (cheap: they run in the sweeps), and on the realistic env the laws tuned there and both real-loop MPCs.
DEFAULT_SET = fbtc,fsmc,fsmc-sign,bsmc,bsmc-kinematic,kanayama,stsmc,ppo,residual-stsmc,distilled,fbtc-tuned,fsmc-tuned,fsmc-sign-tuned,$\
	bsmc-tuned,bsmc-kinematic-tuned,kanayama-tuned,stsmc-tuned
STRESSOR_SET = $(DEFAULT_SET),stsmc-predicted,bsmc-predicted,fsmc-predicted,distilled-realistic
REALISTIC_SET = $(STRESSOR_SET),fbtc-predicted,fsmc-sign-predicted,bsmc-kinematic-predicted,kanayama-predicted,$\
	stsmc-realistic-tuned,fsmc-realistic-tuned,bsmc-realistic-tuned,stsmc-predicted-realistic-tuned,bsmc-predicted-realistic-tuned,$\
	mpc-predicted,mpc-real-loop

# The result files under docs/results/ and the site's tables generated from them (docs/development.md, "The results on
# this site"): the runs go to results/published/, wmr_bench.published keeps their aggregates, a slice of their episodes
# and the figures the pages show. Long (minutes): run it when a change moves the results; commit docs/results/ with it.
results: install
	$(VENV)/bin/wmr bench --agents $(STRESSOR_SET) --stressors all --no-progress --out results/published/bench
	$(VENV)/bin/wmr bench --agents $(REALISTIC_SET) --env WMRSlipRealistic-v0 --scenarios random --difficulties 1 --no-progress \
		--out results/published/realistic
	$(VENV)/bin/wmr paper --out results/published/paper
	$(VENV)/bin/wmr bench --agents $(MPC_SET) --scenarios paper,random --difficulties 1 --no-progress --out results/published/mpc
	$(PY) -m wmr_bench.published

# The RL leaderboard (docs/learning.md). First `make tune-learners`: each algorithm's hyperparameters tuned on one budget,
# TUNE_TRIALS trials of TUNE_STEPS env steps each, the same for every algorithm (wmr tune-learner; resumable), its result
# and journal copied to data/tuning/learners/<algo>/ (commit them: the learning page's table reads them). Then `make
# leaderboard`: five seeds of each from scratch on its tuned YAML (runs/tune-learner/, else the committed study's in
# data/tuning/learners/, else its shipped one: train/<algo>.yml, PPO's
# train/ppo_objective.yml), PPO for LEADERBOARD_PPO_STEPS env steps and the off-policy learners for
# LEADERBOARD_OFF_POLICY_STEPS (about the same wall time per seed here), each chosen on held-out evaluations at the
# benchmark's 0.01 s whatever the period it trains at; the models copied to data/leaderboard/<algo>/seed_S/, and their
# ranking beside the default set on the benchmark's held-out episodes and on fresh ones, published into
# docs/results/leaderboard/. Resumable: rerun either after a kill, finished trials and seeds are kept. Neither replaces
# what it did not make: a committed study or model folder that its runs/ did not produce stops it (move it away first).
# An algorithm of LEADERBOARD_EXTENDED also trains on to each budget of LEADERBOARD_EXTENDED_STEPS in turn: the run of
# the budget before copied to runs/leaderboard/<algo>-<K>k (K the steps in thousands, EXTENDED_K) and resumed there, each seed
# from its latest model, the models kept in data/leaderboard/<algo>-<K>k/ and ranked as <algo>-<K>k-scratch beside
# the budget's own.
LEADERBOARD_ALGOS ?= ppo sac td3 tqc crossq
# An algorithm of LEADERBOARD_BASE also trains five seeds on its base YAML (train/<algo>.yml, PPO's
# train/ppo_objective.yml) where a tuned one exists, kept in data/leaderboard/<algo>-base/ and ranked as
# <algo>-base-scratch: PPO's 200,000-step study chose a YAML that does worse over its 10 M steps (docs/learning.md).
LEADERBOARD_BASE ?= ppo
LEADERBOARD_EXTENDED ?= tqc
LEADERBOARD_EXTENDED_STEPS ?= 1200000 1800000
EXTENDED_K = $(foreach steps,$(LEADERBOARD_EXTENDED_STEPS),$(shell expr $(steps) / 1000))
EXTENDED_BUDGETS = $(join $(EXTENDED_K),$(foreach steps,$(LEADERBOARD_EXTENDED_STEPS),:$(steps)))
# The shipped learners ranked beside the seeds (each `python -m wmr_bench.shipping`'s choice; opt-in agents), comma-separated
LEADERBOARD_SHIPPED ?= tqc
# Runs of LEADERBOARD_SNAPSHOTS (names under runs/leaderboard/) also rank as snapshot ensembles of their newest
# checkpoints (benchmarks/snapshot_ensembles.py picks K on the selection episodes), kept in
# data/leaderboard/<name>-snapshots/ (built where absent) and ranked as <name>-snapshots-scratch.
LEADERBOARD_SNAPSHOTS ?= tqc $(foreach k,$(EXTENDED_K),tqc-$(k)k)
comma = ,
LEADERBOARD_AGENTS = $(DEFAULT_SET)$(if $(LEADERBOARD_SHIPPED),$(comma)$(LEADERBOARD_SHIPPED))
LEADERBOARD_SEEDS ?= 0-4
LEADERBOARD_PPO_STEPS ?= 10000000
LEADERBOARD_OFF_POLICY_STEPS ?= 600000
LEADERBOARD_CPUS ?= 2
# torch, or sbx: SAC, TD3, TQC and CrossQ tuned and trained by SBX (--backend sbx, the sbx extra installed); PPO by torch
LEADERBOARD_BACKEND ?= torch
SBX_ALGOS = sac td3 tqc crossq
BACKEND_OF_ALGO = case " $(SBX_ALGOS) " in *" $$algo "*) backend=$(LEADERBOARD_BACKEND);; *) backend=torch;; esac
# The seeds of run $$run (models $$algo/) kept in data/leaderboard/$$name/, refusing to replace another model
KEEP_SEEDS = for seed in $$run/seed_*; do kept=data/leaderboard/$$name/$$(basename $$seed); mkdir -p data/leaderboard/$$name; \
		if [ ! -e $$kept ]; then cp -r $$seed/$$algo $$kept; \
		elif ! diff -rq $$seed/$$algo $$kept > /dev/null; then echo "make leaderboard: $$kept is not the model of $$seed;" \
			"move it away first" >&2; exit 1; fi; done
# Stops if data/leaderboard/$$name holds models that runs/leaderboard/$$name did not train
REFUSE_FOREIGN_SEEDS = if [ ! -d runs/leaderboard/$$name ] && [ -d data/leaderboard/$$name ]; then echo "make leaderboard:" \
		"data/leaderboard/$$name holds models that runs/leaderboard/$$name did not train; move it away first (the ranking" \
		"would read those, not the new seeds)" >&2; exit 1; fi
TUNE_TRIALS ?= 16
TUNE_STEPS ?= 200000
tune-learners: install $(if $(filter sbx,$(LEADERBOARD_BACKEND)),install-sbx)
	for algo in $(LEADERBOARD_ALGOS); do \
		if [ -d runs/tune-learner/$$algo ]; then resume=--resume; \
		elif [ -d data/tuning/learners/$$algo ]; then echo "make tune-learners: data/tuning/learners/$$algo holds a study that" \
			"runs/tune-learner/$$algo did not run; move it away first (a new study would replace it)" >&2; exit 1; \
		else resume=; fi; \
		$(BACKEND_OF_ALGO); \
		$(VENV)/bin/wmr tune-learner $$algo --backend $$backend --trials $(TUNE_TRIALS) --steps $(TUNE_STEPS) --out runs/tune-learner $$resume || exit 1; \
		mkdir -p data/tuning/learners/$$algo; \
		cp runs/tune-learner/$$algo/$$algo-tuned.yml runs/tune-learner/$$algo/$$algo-tuned.json runs/tune-learner/$$algo/study.journal \
			data/tuning/learners/$$algo/ || exit 1; \
	done

install-sbx: $(VENV)/.installed-sbx

leaderboard: install $(if $(filter sbx,$(LEADERBOARD_BACKEND)),install-sbx)
	for algo in $(LEADERBOARD_ALGOS); do \
		run=runs/leaderboard/$$algo; tuned=runs/tune-learner/$$algo/$$algo-tuned.yml; \
		[ -f $$tuned ] || tuned=data/tuning/learners/$$algo/$$algo-tuned.yml; \
		$(BACKEND_OF_ALGO); \
		if [ $$algo = ppo ]; then base=train/ppo_objective.yml; else base=train/$$algo.yml; fi; \
		if [ -f $$tuned ]; then conf=$$tuned; else conf=$$base; fi; \
		if [ $$algo = ppo ]; then steps="--total-steps $(LEADERBOARD_PPO_STEPS) --eval-freq 500000"; \
		else steps="--total-steps $(LEADERBOARD_OFF_POLICY_STEPS) --eval-freq 50000"; fi; \
		name=$$algo; $(REFUSE_FOREIGN_SEEDS); \
		if [ -d $$run ]; then start="--resume $$run"; else start="--out $$run"; fi; \
		settings="--seeds $(LEADERBOARD_SEEDS) --num-cpus $(LEADERBOARD_CPUS) --eval-dt 0.01 --no-progress-bar"; \
		options="--algo $$algo --backend $$backend --conf-file $$conf $$settings"; \
		$(VENV)/bin/wmr train $$options $$steps $$start || exit 1; \
		$(KEEP_SEEDS); \
		case " $(LEADERBOARD_BASE) " in *" $$algo "*) if [ $$conf != $$base ]; then \
			name=$$algo-base; run=runs/leaderboard/$$name; $(REFUSE_FOREIGN_SEEDS); \
			if [ -d $$run ]; then start="--resume $$run"; else start="--out $$run"; fi; \
			$(VENV)/bin/wmr train --algo $$algo --backend $$backend --conf-file $$base $$settings $$steps $$start || exit 1; \
			$(KEEP_SEEDS); run=runs/leaderboard/$$algo; \
		fi;; esac; \
		case " $(LEADERBOARD_EXTENDED) " in *" $$algo "*) for budget in $(EXTENDED_BUDGETS); do \
			steps=$${budget#*:}; name=$$algo-$${budget%%:*}k; $(REFUSE_FOREIGN_SEEDS); \
			[ -d runs/leaderboard/$$name ] || cp -r $$run runs/leaderboard/$$name || exit 1; run=runs/leaderboard/$$name; \
			$(VENV)/bin/wmr train $$options --total-steps $$steps --eval-freq 50000 --resume $$run || exit 1; \
			$(KEEP_SEEDS); \
		done;; esac; \
	done
	$(PY) -m benchmarks.snapshot_ensembles $(foreach name,$(LEADERBOARD_SNAPSHOTS),runs/leaderboard/$(name)/seed_*) --out results/leaderboard/snapshot_ensembles.json \
		$(foreach name,$(LEADERBOARD_SNAPSHOTS),$(if $(wildcard data/leaderboard/$(name)-snapshots),,--build $(name)=data/leaderboard/$(name)-snapshots))
	for set in "held-out --seed 100000" "fresh --seed 200000"; do \
		OMP_NUM_THREADS=1 $(VENV)/bin/wmr bench --agents $(LEADERBOARD_AGENTS) $(foreach algo,$(LEADERBOARD_ALGOS),--model $(algo)-scratch=data/leaderboard/$(algo)) \
			$(foreach algo,$(LEADERBOARD_BASE),--model $(algo)-base-scratch=data/leaderboard/$(algo)-base) \
			$(foreach algo,$(LEADERBOARD_EXTENDED),$(foreach k,$(EXTENDED_K),--model $(algo)-$(k)k-scratch=data/leaderboard/$(algo)-$(k)k)) \
			$(foreach name,$(LEADERBOARD_SNAPSHOTS),--model $(name)-snapshots-scratch=data/leaderboard/$(name)-snapshots) \
			--scenarios random --difficulties 1 --no-plots --no-progress --num-cpus 1 --out results/leaderboard/$${set%% *} $${set#* } || exit 1; \
	done
	$(PY) -m wmr_bench.published --tables-only --leaderboard results/leaderboard

paper: install
	$(VENV)/bin/wmr paper

train: install
	$(VENV)/bin/wmr train

# Mutation testing (README, "Development"): too long for CI. A fresh mutmut run over the modules of
# [tool.mutmut] in pyproject.toml, then mutation/report.md. baselines/ is imported as wmr_baselines and
# mutmut names modules by path, hence the symlink for the run and the report (mutmut show); one BLAS/torch thread per worker.
mutate: install-dev
	$(PY) -m pip install --quiet -e ".[dev,mutation]"
	rm -rf mutants && mkdir mutants && date +%s > mutants/started
	ln -sfn baselines wmr_baselines
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 $(VENV)/bin/mutmut run --max-children 2 && $(PY) -m mutation.report; \
	  status=$$?; rm -f wmr_baselines; exit $$status

clean:
	rm -rf $(VENV) results results-paper .pytest_cache mutants site
