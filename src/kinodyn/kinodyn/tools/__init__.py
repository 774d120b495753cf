# SPDX-License-Identifier: Apache-2.0
"""The tools: the kinodyn command, plots, the demo, process helpers."""
