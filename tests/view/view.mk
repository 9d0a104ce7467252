# SPDX-License-Identifier: MIT
# qimu view (host_tools/src/qimu/view.py): the orientation stream as a live 3D board in a web
# page, tested in Debian's headless Chromium. Included from the top-level Makefile.
#
#   make test-view        qimu-replay --stream pty -> qimu view -> headless Chromium: the
#                         orientation the page drew vs the stream's (0.5 deg), across the port
#                         closing and opening again; a screenshot must show the board; the
#                         HTTP server's files and hosts; the command's help and errors
#   make view-screenshot  the same test, its screenshot copied to docs/qimu-view.png (README)

VIEW_SHOT := docs/qimu-view.png

.PHONY: test-view view-screenshot
test-view: $(VENV)/.installed $(REPLAY)
	@$(call require,chromium,chromium); \
	 $(VENV)/bin/python -m pytest -q -rs tests/view

view-screenshot: $(VENV)/.installed $(REPLAY)
	@$(call require,chromium,chromium); \
	 QIMU_VIEW_SHOT=$(abspath $(VIEW_SHOT)) $(VENV)/bin/python -m pytest -q -s tests/view \
	     -k reopened_port && echo "wrote $(VIEW_SHOT)"
TEST_GROUPS += test-view
