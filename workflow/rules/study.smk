# The perceptual studies (thesis 7.4-7.8) as static jsPsych experiments (issue #25).
