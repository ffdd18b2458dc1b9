# The Pi runtime (firmware/): HAL, drivers, 50 Hz loop, safety, checkpoints,
# systemd unit, deployment; SITL bridge in sim/sitl/.
#
#   make firmware            build/firmware/host/needsbotd (this machine)
#   make firmware-aarch64    build/firmware/aarch64/needsbotd (64-bit Pi OS)
#   make firmware-armhf      build/firmware/armhf/needsbotd (32-bit Pi OS)
#   make test-firmware       unit tests (host, ASan+UBSan, aarch64 + armhf
#                            under qemu),
#                            unit file, flash/install stand-in, SITL
#   make bench-firmware      tick CPU time, p99 jitter, RSS after 10,000 ticks
#   make flash PI=user@host  cross-build (ARCH=aarch64|armhf), copy, install,
#                            restart the service on the Pi over ssh
#   make install             on the Pi: native build and install, the
#                            service user needsbot made by systemd-sysusers
#                            (DESTDIR, PREFIX, SYSTEMCTL, SYSUSERS overridable)

.PHONY: firmware firmware-aarch64 firmware-armhf test-firmware \
        test-firmware-unit test-firmware-asan test-firmware-cross test-firmware-deploy \
        test-firmware-sitl bench-firmware flash install

TEST_TARGETS += test-firmware
BENCH_TARGETS += bench-firmware

FW_BUILD := $(BUILD)/firmware
# Every runtime module except main; the unit tests link the same list,
# with the shared/ C (the one list, compiled for each flavour).
FW_LIB_SRCS := $(filter-out firmware/fw_main.c,$(wildcard firmware/*.c))
FW_HDRS := $(wildcard firmware/*.h)
FW_TEST_SRCS := $(wildcard tests/firmware/test_*.c)
FW_TEST_HDRS := $(wildcard tests/firmware/*.h)
FW_INC := -Ifirmware -Ishared
FW_CROSS := aarch64 armhf

# The runtime, for this machine and both Pi OS architectures; the unit
# tests for every flavour (host, ASan+UBSan, aarch64, armhf).  The runtime
# is optimised across its units (link-time optimisation): one tick calls
# into a dozen files (loop, safety, devices, drivers, bus, controller), and
# a tick's CPU time on the real clock, caches cold after the 20 ms sleep,
# was 1.4 us (15 %) above the one-file loop's without it, 0.2 us with it
# (make bench-firmware, paired runs).  IEEE results do not change:
# -ffp-contract=off holds across units, and no flag lets GCC reassociate.
FW_LTO := -flto=auto
$(call C_PROGRAM,firmware,needsbotd,firmware/fw_main.c $(FW_LIB_SRCS) $(SHARED_SRCS),$(FW_HDRS) $(SHARED_HDRS),$(FW_INC) $(FW_LTO),@INIH@,host $(FW_CROSS))
$(call C_PROGRAM,firmware,test_firmware,$(FW_TEST_SRCS) $(FW_LIB_SRCS) $(SHARED_SRCS),$(FW_TEST_HDRS) $(FW_HDRS) $(SHARED_HDRS),$(FW_INC) -Itests/firmware,-lcmocka @INIH@ -pthread,$(FLAVOURS))

firmware: $(FW_BUILD)/host/needsbotd
firmware-aarch64: $(FW_BUILD)/aarch64/needsbotd
firmware-armhf: $(FW_BUILD)/armhf/needsbotd

# ---- tests ---------------------------------------------------------------------

# The C tests find their data (configs, vectors) relative to the repo root
# and write scratch files to FW_TEST_TMP.
test-firmware-unit: $(FW_BUILD)/host/test_firmware
	$(call RUN_EACH,firmware,test_firmware,host,,FW_TEST_TMP=$(FW_BUILD)/@F@/tmp)

test-firmware-asan: $(FW_BUILD)/asan/test_firmware
	$(call RUN_EACH,firmware,test_firmware,asan,,FW_TEST_TMP=$(FW_BUILD)/@F@/tmp)

# Cross: the unit tests under qemu-user, then the cross-built runtime makes
# the same decisions as the host build on the built-in emulated robot.
test-firmware-cross: $(foreach f,$(FW_CROSS),$(FW_BUILD)/$(f)/test_firmware $(FW_BUILD)/$(f)/needsbotd) \
                     $(FW_BUILD)/host/needsbotd test-firmware-unit
	$(call RUN_EACH,firmware,test_firmware,$(FW_CROSS),,FW_TEST_TMP=$(FW_BUILD)/@F@/tmp)
	$(foreach f,$(FW_CROSS),bash tests/firmware/test_cross_binary.sh "$(FLAVOUR_RUN_$(f))" $(FW_BUILD)/$(f)/needsbotd &&) true

test-firmware-deploy: $(FW_BUILD)/host/needsbotd $(FW_BUILD)/aarch64/needsbotd test-firmware-unit
	bash tests/firmware/test_deploy.sh
	bash tests/firmware/test_signal.sh $(FW_BUILD)/host/needsbotd

# SITL needs the project's venv (pybullet, the trainer) and the unit tests'
# fixture policy; it also runs the Pi binaries under qemu-user.
test-firmware-sitl: $(foreach f,host $(FW_CROSS),$(FW_BUILD)/$(f)/needsbotd) \
                    $(VENV)/.built test-firmware-unit
	$(PY) -m pytest -rxs tests/firmware

test-firmware: test-firmware-unit test-firmware-asan test-firmware-cross test-firmware-deploy test-firmware-sitl
	@echo "test-firmware: unit (host, ASan+UBSan, aarch64, armhf), deploy and SITL tests passed"

# ---- bench ------------------------------------------------------------------------

# The bench reuses the unit tests' fixture config (greedy.ini); make it
# quietly when it is missing.
bench-firmware: $(FW_BUILD)/host/needsbotd $(FW_BUILD)/host/test_firmware
	@test -f $(FW_BUILD)/host/tmp/greedy.ini || \
	  $(MAKE) --no-print-directory test-firmware-unit > $(FW_BUILD)/bench-fixtures.log 2>&1
	bash tests/firmware/bench_firmware.sh $(FW_BUILD)/host/needsbotd

# ---- deployment ---------------------------------------------------------------------

# make flash PI=pi@needsbot.local [ARCH=armhf] [POLICY=runs/.../policy.nlp]
# (the policy's task settings, the .ini beside it, go along).
ARCH ?= aarch64
PI ?=
POLICY ?=
SSH ?= ssh
SCP ?= scp
flash: $(FW_BUILD)/$(ARCH)/needsbotd
	@test -n "$(PI)" || { echo "make flash: name the Pi, e.g. make flash PI=pi@needsbot.local" >&2; exit 2; }
	SSH="$(SSH)" SCP="$(SCP)" bash firmware/deploy/flash.sh "$(PI)" \
	  $(FW_BUILD)/$(ARCH)/needsbotd "$(POLICY)"

# On the Pi: sudo make install [POLICY=...]; DESTDIR=/some/root stages it.
DESTDIR ?=
PREFIX ?= /usr/local
SYSTEMCTL ?= systemctl
SYSUSERS ?= systemd-sysusers
install: $(FW_BUILD)/host/needsbotd
	bash firmware/deploy/bundle.sh $(FW_BUILD)/install-bundle $(FW_BUILD)/host/needsbotd "$(POLICY)"
	DESTDIR="$(DESTDIR)" PREFIX="$(PREFIX)" SYSTEMCTL="$(SYSTEMCTL)" SYSUSERS="$(SYSUSERS)" \
	  bash firmware/deploy/install.sh $(FW_BUILD)/install-bundle
