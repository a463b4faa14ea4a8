"""The networks of ORB-SfMLearner (ICRA 2025), plain PyTorch, one file a network.

* :mod:`orbsfm.models.encoders` -- ``resnet_encoder``: torchvision ResNet-18/50
  returning its 5 feature maps, optional ImageNet init from a local file.
* :mod:`orbsfm.models.depth` -- ``DepthNet``: ResNet encoder + U-Net disparity
  decoder (monodepth2 / SC-SfMLearner).
* :mod:`orbsfm.models.pose` -- ``PoseDecoder`` and the three pose networks
  ``PoseNetBaseline``, ``PoseNetConcat``, ``PoseNetAttention``, plus
  ``make_posenet``.

Nothing is imported here, so ``import orbsfm.models`` stays cheap; import the
submodules (which import torch) where they are needed.
"""
