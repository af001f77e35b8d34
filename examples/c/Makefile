# The C examples against the static library, as a flight stack would build them.
#
#   cargo build --release -p quad-ffi        # target/release/libquadrs.a
#   make -C examples/c                       # build/figure8, build/hover
#
# -ffp-contract=off: no fused multiply-add contraction, so that the C loop rounds as
# the Rust loop does (compared bit for bit by scripts/test_ffi.sh).
ROOT    ?= ../..
LIBDIR  ?= $(ROOT)/target/release
CC      ?= cc
CFLAGS  ?= -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -g -Wall -Wextra -Werror -ffp-contract=off
# what the Rust standard library needs from the system (cargo rustc -- --print native-static-libs)
LDLIBS  ?= -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc

BUILD   ?= build

all: $(BUILD)/figure8 $(BUILD)/hover

$(BUILD)/%: %.c $(ROOT)/include/quadrs.h $(LIBDIR)/libquadrs.a
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -I$(ROOT)/include $< $(LIBDIR)/libquadrs.a $(LDLIBS) -o $@

clean:
	rm -rf $(BUILD)

.PHONY: all clean
