# shadelab's llvmpipe peer. `make` builds ./glpeer; `make O=DIR` builds DIR/glpeer
# (scripts/bench.sh uses target/bench-scratch/peers).
# Debian 12: gcc make libegl-dev libgl-dev libopengl-dev (headers, glvnd) and
# libegl-mesa0 libgl1-mesa-dri (Mesa's EGL and llvmpipe, at run time).
CC      = gcc
CFLAGS  ?= -O2 -Wall -Wextra -std=c11
LDLIBS  = -lEGL -lOpenGL -lm
O       ?= .

$(O)/glpeer: glpeer.c
	$(CC) $(CFLAGS) -o $@ glpeer.c $(LDLIBS)

clean:
	rm -f $(O)/glpeer

.PHONY: clean
