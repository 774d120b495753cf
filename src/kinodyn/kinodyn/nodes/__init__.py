# SPDX-License-Identifier: Apache-2.0
"""The nodes: one module per node, and their parameter declarations."""
