# Two set-up commands on a fresh machine: `make shots` and `make test`.
# Both create the virtual environment if needed, install requirements.txt, and make sure the Debian
# packages the GL paths need are present (installed with apt when run as root, else named and refused).

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
# Mesa's EGL + DRI (llvmpipe), libOpenGL (PyOpenGL, the legacy path), OSMesa, Xvfb for the window tests,
# Khronos' glslangValidator (the GLSL ES export's independent compiler) and Chromium (the web page's tests,
# headless, WebGL2 through SwiftShader).
SYSTEM_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6 xvfb xauth glslang-tools chromium
# Not every Mesa release still ships OSMesa (Mesa 25.1 removed it): that one may be missing. Without
# glslang-tools or chromium only their tests are skipped (each says why).
OPTIONAL_PACKAGES := libosmesa6 glslang-tools chromium

.PHONY: shots test test-fast bench sysdeps venv clean

shots: sysdeps venv
	$(PY) -m app shots -o out

test: sysdeps venv
	$(PY) -m pytest -q

# Under a minute: what is not marked slow, display or network (pyproject.toml lists the markers).
test-fast: sysdeps venv
	$(PY) -m pytest -q -m "not slow and not display and not network"

bench: sysdeps venv
	$(PY) -m app bench -o out/bench

venv: $(VENV)/.installed

$(VENV)/.installed: requirements.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	touch $@

sysdeps:
	@missing=""; optional=""; \
	for p in $(SYSTEM_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q 'install ok installed' && continue; \
	  case " $(OPTIONAL_PACKAGES) " in *" $$p "*) optional="$$optional $$p";; *) missing="$$missing $$p";; esac; \
	done; \
	if [ -n "$$optional" ] && [ -z "$$missing" ] && [ -e .sysdeps-optional-unavailable ]; then optional=""; fi; \
	if [ -z "$$missing$$optional" ]; then exit 0; fi; \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing Debian packages:$$missing$$optional"; \
	  DEBIAN_FRONTEND=noninteractive apt-get update -qq >/dev/null || exit 1; \
	  for p in $$missing; do \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$p >/dev/null \
	      || { echo "error: apt-get could not install $$p"; exit 1; }; \
	  done; \
	  for p in $$optional; do \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$p >/dev/null \
	      || { echo "note: $$p is not available here; its tests will be skipped"; touch .sysdeps-optional-unavailable; }; \
	  done; \
	elif [ -n "$$missing" ]; then \
	  echo "error: missing Debian packages:$$missing$$optional (install them: sudo apt-get install$$missing$$optional)"; exit 1; \
	else \
	  echo "note: optional Debian package$$optional is not installed; its tests will be skipped"; \
	fi

clean:
	rm -rf out test-results .pytest_cache .sysdeps-optional-unavailable
