"""Cross-robot transfer (thesis chapter 5): a tool path placed, turned by the rotation search
and followed on another arm (``retarget``), and workspace maps over the table
(``workspace``, with a reference implementation in ``workspace_reference``)."""
