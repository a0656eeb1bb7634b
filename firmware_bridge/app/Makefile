# The BEAVIS app as an out-of-tree build of the Crazyflie firmware (bitcraze's own app examples'
# layout): `make CRAZYFLIE_BASE=/path/to/crazyflie-firmware` builds build/cf2.bin, `make cload`
# flashes it over the radio. The README says how, step by step.
ifeq ($(CRAZYFLIE_BASE),)
$(error give the firmware tree: make CRAZYFLIE_BASE=/path/to/crazyflie-firmware (README.md))
endif

OOT_CONFIG := $(PWD)/app-config
# The core includes only its own headers: the firmware's include paths reach the glue.
EXTRA_CFLAGS += -I$(PWD)/src

include $(CRAZYFLIE_BASE)/tools/make/oot.mk
