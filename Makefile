# Convenience targets; ./dev.sh does the work (and works where make is not installed yet).
.PHONY: demo test bench build
demo test bench build:
	./dev.sh $@
