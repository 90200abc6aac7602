# Table of contents: the chapters follow the thesis's sections.
format: jb-book
root: book/intro
parts:
  - caption: "Data (thesis section 4)"
    numbered: true
    chapters:
      - file: book/data
      - file: book/preprocessing
  - caption: "Retargeting methods (thesis section 5)"
    numbered: true
    chapters:
      - file: book/solve
      - file: book/characters
      - file: book/rbfn
      - file: book/rnn
      - file: book/rnn_multiple
      - file: book/rnn_hidden
      - file: book/rnn_inputs
      - file: book/rnn_steps
      - file: book/rnn_windows
      - file: book/rnn_dropout
      - file: book/rnn_batch
      - file: book/rnn_iterations
      - file: book/rnn_cells
      - file: book/rnn_best
  - caption: "Results and discussion (thesis sections 6 to 8)"
    numbered: true
    chapters:
      - file: book/results_cost
      - file: book/results_study
      - file: book/results_render
      - file: book/discussion
  - caption: "Your own capture"
    chapters:
      - file: book/retarget
  - caption: "Back matter"
    chapters:
      - file: book/teachers
      - file: book/bibliography
